#!/usr/bin/python3
"""Fails when a hand-kept list of an enumeration's names is in the tree.

The names of the safety states, control modes, law statuses, fault types, bus
fault types, driver statuses and CAN bus states come from their C++ tables
only; every other language reads them from what tank-names generates
(config/names.json, hil/scripts/tank_names.py, the completion's and the fuzz
dictionaries' blocks). This check reads the enumerations from
config/names.json and scans the tracked code (C++, Python, JavaScript, CSS,
shell, CMake, YAML, fuzz dictionaries; not docs, man pages or JSON data) for
a list of them kept by hand: MIN_NAMES or more distinct names of one
enumeration (all of them, for a smaller one) within WINDOW lines. The
Makefile and the bash completion count as shell.

A name counts where code spells it as data: a string literal that is the
name, names inside a string literal ("one of a, b, c"), an object key
(`name: value`), and in shell, CMake and CSS any word. Comments and Python
docstrings are prose and do not count. Not a list:
  - a table's own row, where the line spells the enumerator and its name
    (`{SafetyState::running, "running", ...}`);
  - a generated block (between "BEGIN GENERATED" and "END GENERATED" lines)
    and the generated files themselves.

    check_names.py --source-dir DIR      scans DIR's tracked files
    check_names.py --self-test           plants lists in a scratch tree and
                                         checks that each is reported, and
                                         that what is not a list is not
"""
import argparse
import json
import os
import re
import subprocess
import sys
import tempfile

MIN_NAMES = 3
WINDOW = 3
NAMES_JSON = "config/names.json"
GENERATED = {NAMES_JSON, "hil/scripts/tank_names.py"}
# Prose, and data that uses the names rather than listing them.
SKIP_DIRS = ("docs/", "man/")
C_LIKE = (".cpp", ".hpp", ".h", ".c", ".js")
PYTHON = (".py",)
WORDS = (".sh", ".bash", ".cmake", ".css", ".html")
QUOTED = (".dict", ".yml", ".yaml")


def enumerations(names_path):
    with open(names_path, encoding="utf-8") as f:
        doc = json.load(f)
    return {table: [row["name"] for row in rows] for table, rows in doc.items() if isinstance(rows, list)}


def kind_of(path):
    base = os.path.basename(path)
    if path.endswith(C_LIKE):
        return "c"
    if path.endswith(PYTHON):
        return "py"
    if path.endswith(WORDS) or base in ("CMakeLists.txt", "Makefile") or "/completion/" in "/" + path:
        return "words"
    if path.endswith(QUOTED):
        return "quoted"
    return None


WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
KEY = re.compile(r"(?<![:.\w])([a-z_][a-z0-9_]*)\s*:(?!:)")


def strip_code(text, kind):
    """Per line: (the code without comments, [the contents of its string literals])."""
    out = []
    i, n = 0, len(text)
    code, strings = [], []
    in_block_comment = False
    quote = None       # the open string's delimiter
    opened_after = ""  # the code before it
    literal = []
    triple = False     # a Python triple-quoted string (a docstring: prose)

    def end_line():
        out.append(("".join(code), list(strings)))
        code.clear()
        strings.clear()

    def before():
        """The code just before the literal that opens now (its last non-blank character)."""
        k = len(code) - 1
        while k >= 0 and code[k] in " \t":
            k -= 1
        return "".join(code[max(0, k - 5):k + 1])

    while i < n:
        c = text[i]
        if c == "\n":
            if quote is not None and not triple and quote != "`":
                strings.append(("".join(literal), opened_after))  # an unterminated literal ends with its line
                literal.clear()
                quote = None
            elif quote is not None and not triple:
                strings.append(("".join(literal), opened_after))
                literal.clear()
            end_line()
            i += 1
            continue
        if in_block_comment:
            if text.startswith("*/", i):
                in_block_comment = False
                i += 2
            else:
                i += 1
            continue
        if quote is not None:
            if c == "\\" and i + 1 < n and text[i + 1] != "\n":
                literal.append(text[i:i + 2])
                i += 2
                continue
            if triple and text.startswith(quote * 3, i):
                quote, triple = None, False
                literal.clear()
                i += 3
                continue
            if not triple and c == quote:
                strings.append(("".join(literal), opened_after))
                literal.clear()
                quote = None
                i += 1
                continue
            if not triple:
                literal.append(c)
            i += 1
            continue
        if kind == "c" and text.startswith("//", i):
            while i < n and text[i] != "\n":
                i += 1
            continue
        if kind == "c" and text.startswith("/*", i):
            in_block_comment = True
            i += 2
            continue
        if kind == "py" and c == "#":
            while i < n and text[i] != "\n":
                i += 1
            continue
        if kind == "c" and text.startswith('R"', i) and (i == 0 or not text[i - 1].isalnum()):
            # A C++ raw string: R"delim( ... )delim"
            m = re.match(r'R"([^(\s]{0,16})\(', text[i:])
            if m:
                close = ")" + m.group(1) + '"'
                j = text.find(close, i + m.end())
                j = n if j < 0 else j
                body = text[i + m.end():j]
                lines = body.split("\n")
                after = before()
                for k, part in enumerate(lines):
                    strings.append((part, after))
                    if k < len(lines) - 1:
                        end_line()
                code.append('""')
                i = j + len(close)
                continue
        if kind == "py" and (text.startswith('"""', i) or text.startswith("'''", i)):
            quote, triple = c, True
            i += 3
            continue
        if c in "\"'" or (kind == "c" and c == "`"):
            if kind == "c" and c == "'" and i + 2 < n and (text[i + 2] == "'" or text[i + 1] == "\\"):
                # a C character literal such as 'a' or '\n'
                close = text.find("'", i + 1 + (text[i + 1] == "\\"))
                i = close + 1 if close > 0 else i + 1
                continue
            quote = c
            opened_after = before()
            code.append('""')
            i += 1
            continue
        code.append(c)
        i += 1
    end_line()
    return out


SEPARATOR = r"(?:\s*[,|/]\s*|\s+or\s+|,\s*or\s+|\s+)"


def literal_names(content, names, after="", tables=None):
    """The names a string literal lists: the literal itself when it is a name
    (unless it is a value, after `:`, or JSON text), or a run of two or more
    names in a row inside it ("one of a, b, c", "a|b|c"). A name in prose
    ("the sensor stopped") does not count. With `tables` (the enumerations'
    name sets), a run lists only the names of a table it holds two or more
    of: plain words of different tables in a row ("sensor stopped": a fault
    class, a safety state) are prose, not a list."""
    s = content.strip()
    if s in names:
        return set() if after.endswith(":") and not after.endswith("::") else {s}
    if re.search(r'\{\s*"|"\s*:', s):
        return set()  # JSON text: a fixture's data, not a list
    found = set()
    words = WORD.findall(s)
    pattern = re.compile(r"(?<![\w'-])(" + "|".join(sorted(map(re.escape, names), key=len, reverse=True)) +
                         r")(?:" + SEPARATOR + r"(?:" + "|".join(sorted(map(re.escape, names), key=len, reverse=True))
                         + r"))+(?![\w'-])") if words else None
    if pattern:
        for m in pattern.finditer(s):
            run = {w for w in WORD.findall(m.group(0)) if w in names}
            if tables is None:
                found |= run
            else:
                for t in tables:
                    if len(run & t) >= 2:
                        found |= run & t
    return found


def tokens_per_line(text, kind, names, tables=None):
    """For each line, the names it spells as data (a set)."""
    lines = text.split("\n")
    result = []
    if kind in ("c", "py"):
        for (code, strings), raw in zip(strip_code(text, kind), lines):
            found = set()
            for content, after in strings:
                found |= literal_names(content, names, after, tables)
            found |= {m.group(1) for m in KEY.finditer(code) if m.group(1) in names}
            # A table's own row: the line spells the enumerator and its name.
            found -= {w for w in found if re.search(r"::" + w + r"\b", code)}
            result.append(found)
        return result
    for raw in lines:
        line = raw
        stripped = line.lstrip()
        if stripped.startswith(("#", "//", "/*", "*")):
            result.append(set())
            continue
        line = re.sub(r"(^|\s)#.*$", "", line) if kind == "words" else line
        found = set()
        for content in re.findall(r'"((?:[^"\\]|\\.)*)"', line):
            found |= literal_names(content, names, tables=tables)
        if kind == "words":
            bare = re.sub(r'"(?:[^"\\]|\\.)*"', " ", line)
            found |= {w for w in WORD.findall(bare) if w in names}
        result.append(found)
    return result


def generated_lines(lines):
    """The indices of the lines inside BEGIN GENERATED ... END GENERATED blocks."""
    inside, skip = False, set()
    for i, line in enumerate(lines):
        if "BEGIN GENERATED" in line:
            inside = True
        elif "END GENERATED" in line:
            inside = False
        elif inside:
            skip.add(i)
    return skip


def scan_file(path, text, enums):
    kind = kind_of(path)
    if kind is None:
        return []
    all_names = {n for ns in enums.values() for n in ns}
    toks = tokens_per_line(text, kind, all_names, [set(ns) for ns in enums.values()])
    for i in generated_lines(text.split("\n")):
        if i < len(toks):
            toks[i] = set()
    problems = []
    for table, ns in enums.items():
        need = min(MIN_NAMES, len(ns))
        members = set(ns)
        last_reported = -WINDOW
        for i in range(len(toks)):
            if not toks[i] & members or i < last_reported + WINDOW:
                continue
            seen = set()
            for j in range(i, min(i + WINDOW, len(toks))):
                seen |= toks[j] & members
            if len(seen) >= need:
                problems.append(f"{path}:{i + 1}: a hand-kept list of {table} ({', '.join(sorted(seen))}); "
                                f"read them from {NAMES_JSON}, hil/scripts/tank_names.py or the C++ table")
                last_reported = i
    return problems


def tracked_files(root):
    try:
        out = subprocess.run(["git", "-C", root, "ls-files", "-z"], check=True, capture_output=True).stdout
        return sorted({p for p in out.decode().split("\0") if p})  # a file in a merge conflict is listed per stage
    except (OSError, subprocess.CalledProcessError):
        files = []
        for d, subdirs, fs in os.walk(root):
            subdirs[:] = [s for s in subdirs if not s.startswith((".", "build"))]
            files += [os.path.relpath(os.path.join(d, f), root) for f in fs]
        return files


def scan_tree(root, files=None):
    enums = enumerations(os.path.join(root, NAMES_JSON))
    problems = []
    for path in sorted(files if files is not None else tracked_files(root)):
        if path in GENERATED or path.startswith(SKIP_DIRS) or kind_of(path) is None:
            continue
        try:
            with open(os.path.join(root, path), encoding="utf-8") as f:
                text = f.read()
        except (OSError, UnicodeDecodeError):
            continue
        problems += scan_file(path, text, enums)
    return problems


def self_test(source_dir):
    """Plants each kind of list (built from the real names, so that the test
    keeps no list itself) and what must not count, and checks the verdicts."""
    enums = enumerations(os.path.join(source_dir, NAMES_JSON))
    states, modes = enums["safety_states"], enums["control_modes"]
    laws = enums["law_statuses"]
    classes = enums["fault_classes"]
    q = lambda ns, d='"': ", ".join(d + n + d for n in ns)  # noqa: E731
    must_report = {
        "a.py": f"ORDER = [{q(states[:3])}]\n",
        "b.js": "const C = {\n" + "".join(f"  {n}: '#000',\n" for n in states[:3]) + "};\n",
        "c.sh": f"modes=({' '.join(modes)})\n",
        "d.cpp": "const char* f(S s) {\n" + "".join(
            f'  case S::x{k}: return "{n}";\n' for k, n in enumerate(laws[:3])) + "}\n",
        "e.cpp": f'const char* m = "must be one of {", ".join(modes)}";\n',
        "f.cpp": f'auto m = std::array{{{q(states[:2])},\n  "{states[2]}"}};\n',
        "g.css": "".join(f".state-{n} {{ color: red; }}\n" for n in states[:3]),
        "completion/tool": f'_reply -W "{" ".join(modes)}"\n',
        "h.dict": "".join(f'"{n}"\n' for n in modes),
        "i.cpp": "auto s = R\"(" + " ".join(modes) + ")\";\n",
        "j.cpp": f'const std::regex r("^({"|".join(states[:3])}) +x$");\n',
        "k.sh": f"for mode in {' '.join(modes)}; do\n  :\ndone\n",
        "l.py": "COLOUR = {\n" + "".join(f'    "{n}": "tab:blue",\n' for n in modes) + "}\n",
        "mixed.cpp": f'const char* m = "one of {states[0]}, {classes[1]}, {states[1]}, {states[2]}";\n',
    }
    must_pass = {
        "row.hpp": "".join(f'    {{S::{n}, "{n}", true}},\n' for n in states[:4]),
        "comment.cpp": f"// the states {', '.join(states[:4])} are faults\n/* {' '.join(modes)} */\n",
        "doc.py": f'"""Modes: {", ".join(modes)}."""\nx = 1  # {" ".join(modes)}\n',
        "two.py": f'for m in ({q(modes[:2])}):\n    pass\n',
        "far.py": f'a = "{states[0]}"\n\n\n\nb = "{states[1]}"\n\n\n\nc = "{states[2]}"\n',
        "gen.sh": f"# BEGIN GENERATED by tank-names\nm=\"{' '.join(modes)}\"\n# END GENERATED\n",
        "enumerators.cpp": "".join(f"  case S::{n}:\n" for n in states[:4]),
        "docs/x.py": f"L = [{q(modes)}]\n",
        "data.json": f'[{q(modes)}]\n',
        "fixture.cpp": "auto doc = R\"({\"faults\": [" + ", ".join('{"type": "' + n + '"}' for n in states[:3]) + "]})\";\n",
        "values.py": "".join(f'f{k} = {{"type": "{n}", "start_s": {k}}}\n' for k, n in enumerate(states[:3])),
        "prose.py": f'print("the {states[0]} state became {states[1]}, then {states[2]}")\n',
        "two_tables.py": f'a = s == "{states[1]}"\nb = "{states[2]}" in t\nassert b, "after the {classes[3]} {states[6]}"\n',
    }
    failures = []
    with tempfile.TemporaryDirectory() as tmp:
        os.makedirs(os.path.join(tmp, "config"))
        os.makedirs(os.path.join(tmp, "completion"))
        os.makedirs(os.path.join(tmp, "docs"))
        with open(os.path.join(tmp, NAMES_JSON), "w", encoding="utf-8") as f:
            with open(os.path.join(source_dir, NAMES_JSON), encoding="utf-8") as src:
                f.write(src.read())
        for name, text in {**must_report, **must_pass}.items():
            with open(os.path.join(tmp, name), "w", encoding="utf-8") as f:
                f.write(text)
        problems = scan_tree(tmp, list(must_report) + list(must_pass) + [NAMES_JSON])
        reported = {p.split(":", 1)[0] for p in problems}
        for name in must_report:
            ok = name in reported
            print(f"self-test: {'reported' if ok else 'MISSED  '} {name}: {must_report[name].splitlines()[0]}")
            if not ok:
                failures.append(f"{name} was not reported")
        for name in must_pass:
            ok = name not in reported
            print(f"self-test: {'passed  ' if ok else 'FLAGGED '} {name}")
            if not ok:
                failures.append(f"{name} was reported: " + "; ".join(p for p in problems if p.startswith(name)))
    for f in failures:
        print("self-test: FAIL: " + f)
    return not failures


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--source-dir", required=True)
    ap.add_argument("--self-test", action="store_true")
    args = ap.parse_args()
    if args.self_test:
        ok = self_test(args.source_dir)
        print("check_names: self-test " + ("passed" if ok else "FAILED"))
        sys.exit(0 if ok else 1)
    problems = scan_tree(args.source_dir)
    for p in problems:
        print(p)
    if problems:
        print(f"check_names: {len(problems)} hand-kept list(s) of enumeration names")
        sys.exit(1)
    print("check_names: no hand-kept list of enumeration names outside the tables and generated files")


if __name__ == "__main__":
    main()
