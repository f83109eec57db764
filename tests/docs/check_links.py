#!/usr/bin/python3
"""Check that every relative link and #anchor in the documentation resolves.

Reads README.md and every docs/**/*.md of the repository, finds inline links
and images ([text](target), ![alt](target)) and reference definitions
([label]: target) outside code, and checks each relative target:

  - the file or directory exists (relative to the page that links it);
  - a #fragment names a heading of the target page (or of the page itself for
    a bare #fragment), with GitHub's anchors: lower case, punctuation other
    than "-" and "_" dropped, spaces to "-", "-1", "-2", ... for repeats; an
    explicit <a id="..."> or <a name="..."> counts too.

Links with a scheme (https:, mailto:, ...) are not fetched. Standard library
only; run with /usr/bin/python3:

    /usr/bin/python3 tests/docs/check_links.py [--root REPO]

Exit status: 0 every link resolves, 1 some do not (each is listed), 2 bad usage.
"""

import argparse
import re
import sys
import unicodedata
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]

FENCE = re.compile(r"^ {0,3}(`{3,}|~{3,})")
HEADING = re.compile(r"^ {0,3}(#{1,6})[ \t]+(.*?)[ \t]*#*[ \t]*$")
INLINE = re.compile(r"!?\[(?:[^\[\]]|\[[^\[\]]*\])*\]\(\s*<?([^()\s<>]*(?:\([^()\s]*\)[^()\s<>]*)*)>?(?:\s+\"[^\"]*\")?\s*\)")
REFDEF = re.compile(r"^ {0,3}\[[^\]]+\]:\s*<?(\S+?)>?(?:\s+[\"'(].*)?$")
HTML_ANCHOR = re.compile(r"<a\s+(?:[^>]*?\s)?(?:id|name)\s*=\s*\"([^\"]+)\"", re.IGNORECASE)
SCHEME = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]*:")
CODE_SPAN = re.compile(r"(`+)(.+?)\1")


def strip_code_spans(line):
    return CODE_SPAN.sub(lambda m: " " * len(m.group(0)), line)


def prose_lines(text):
    """(line number, line) of the lines outside fenced code blocks."""
    fence = None
    for n, line in enumerate(text.splitlines(), 1):
        m = FENCE.match(line)
        if fence is None and m:
            fence = m.group(1)[0] * len(m.group(1))
            continue
        if fence is not None:
            if line.strip().startswith(fence) and set(line.strip()) <= {fence[0]}:
                fence = None
            continue
        yield n, line


def heading_text(raw):
    """What GitHub renders of a heading's inline Markdown, as plain text."""
    text = re.sub(r"!\[([^\]]*)\]\([^)]*\)", r"\1", raw)
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", text)
    text = re.sub(r"<[^>]+>", "", text)
    text = text.replace("`", "")
    text = re.sub(r"(\*\*|__|\*|_)(\S.*?\S|\S)\1", r"\2", text)
    return text


def slug(text):
    out = []
    for ch in heading_text(text).strip().lower():
        cat = unicodedata.category(ch)
        if ch in "-_" or cat[0] in "LMN" or cat == "Pc":
            out.append(ch)
        elif ch == " ":
            out.append("-")
    return "".join(out)


def anchors(path, cache):
    if path not in cache:
        seen = {}
        found = set()
        text = path.read_text(encoding="utf-8")
        for _, line in prose_lines(text):
            for a in HTML_ANCHOR.findall(line):
                found.add(a)
            m = HEADING.match(line)
            if not m:
                continue
            base = slug(m.group(2))
            n = seen.get(base, 0)
            seen[base] = n + 1
            found.add(base if n == 0 else f"{base}-{n}")
        cache[path] = found
    return cache[path]


def links(text):
    for n, line in prose_lines(text):
        m = REFDEF.match(line)
        if m:
            yield n, m.group(1)
            continue
        for m in INLINE.finditer(strip_code_spans(line)):
            yield n, m.group(1)


def pages(root):
    found = [root / "README.md"] if (root / "README.md").exists() else []
    found += sorted((root / "docs").rglob("*.md"))
    return found


def check(root):
    root = root.resolve()
    cache = {}
    problems = []
    count = 0
    for page in pages(root):
        rel_page = page.relative_to(root).as_posix()
        for n, target in links(page.read_text(encoding="utf-8")):
            if not target or SCHEME.match(target):
                continue
            count += 1
            where = f"{rel_page}:{n}: {target}"
            path_part, _, fragment = target.partition("#")
            dest = page if not path_part else (page.parent / path_part)
            try:
                rel_dest = dest.resolve().relative_to(root).as_posix()
            except ValueError:
                problems.append(f"{where}: points outside the repository")
                continue
            if not dest.exists():
                problems.append(f"{where}: {rel_dest} does not exist")
                continue
            if not fragment:
                continue
            if dest.is_dir() or dest.suffix.lower() != ".md":
                problems.append(f"{where}: #{fragment} on {rel_dest}, which is not a Markdown page")
                continue
            if fragment not in anchors(dest.resolve(), cache):
                problems.append(f"{where}: {rel_dest} has no heading with the anchor #{fragment}")
    return count, problems


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--root", default=str(REPO), help="repository root (default: the one holding this script)")
    args = ap.parse_args(argv)
    root = Path(args.root)
    if not root.is_dir():
        print(f"check_links: {root} is not a directory", file=sys.stderr)
        return 2
    count, problems = check(root)
    for p in problems:
        print(f"check_links: BROKEN: {p}", file=sys.stderr)
    if problems:
        print(f"check_links: {len(problems)} of {count} relative links do not resolve", file=sys.stderr)
        return 1
    print(f"check_links: all {count} relative links resolve")
    return 0


if __name__ == "__main__":
    sys.exit(main())
