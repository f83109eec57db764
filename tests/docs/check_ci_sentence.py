#!/usr/bin/env python3
"""README.md's sentence on CI says what .ci/run runs.

.ci/run is the truth: every `make TARGET` line it runs (comments aside), in
order. README.md must have exactly one line starting "CI runs `.ci/run`:" that
names those targets, as `make TARGET`, in the same order and no others.

Usage: check_ci_sentence.py --root REPO
       check_ci_sentence.py --self-test --root REPO   (shows that a drifted sentence fails)
Standard library only.
"""
import argparse
import re
import sys

MAKE = re.compile(r"^\s*make\s+([A-Za-z0-9_.-]+)")
SENTENCE = "CI runs `.ci/run`:"


def ci_targets(script):
    targets = []
    for line in script.splitlines():
        code = line.split("#", 1)[0]
        m = MAKE.match(code)
        if m:
            targets.append(m.group(1))
    return targets


def readme_targets(readme):
    lines = [l for l in readme.splitlines() if l.startswith(SENTENCE)]
    if len(lines) != 1:
        return None, f"README.md has {len(lines)} lines starting with {SENTENCE!r}; want exactly one"
    return re.findall(r"`make ([A-Za-z0-9_.-]+)`", lines[0]), None


def check(script, readme):
    want = ci_targets(script)
    if not want:
        return ".ci/run runs no `make TARGET` line"
    got, err = readme_targets(readme)
    if err:
        return err
    if got != want:
        return (f"README.md says CI runs {', '.join('make ' + t for t in got) or 'nothing'}; "
                f".ci/run runs {', '.join('make ' + t for t in want)}: correct the README's line {SENTENCE!r}")
    return None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--root", required=True)
    ap.add_argument("--self-test", action="store_true")
    a = ap.parse_args()
    with open(f"{a.root}/.ci/run") as f:
        script = f.read()
    with open(f"{a.root}/README.md") as f:
        readme = f.read()
    problem = check(script, readme)
    if a.self_test:
        if problem:
            print(f"check_ci_sentence --self-test: the tree itself fails: {problem}")
            return 1
        drifted = check(script + "\nmake test-asan\n", readme)
        print(f"{'caught' if drifted else 'MISSED'}: a target .ci/run runs that the README does not name")
        return 0 if drifted else 1
    if problem:
        print(f"check_ci_sentence: {problem}")
        return 1
    print(f"check_ci_sentence: README.md and .ci/run agree: {', '.join('make ' + t for t in ci_targets(script))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
