#!/usr/bin/python3
"""Man pages and bash completion, checked against the installed tree.

    check_man.py pages STAGE        every binary in STAGE/usr/bin has its page
                                    (man1 or man8), tankd.json(5) is there, each
                                    page is clean for `mandoc -T lint -W warning`,
                                    and every option and command the binary's own
                                    --help (--help-all where it has commands)
                                    lists appears in its rendered page; each
                                    binary's --version prints "NAME VERSION"
    check_man.py completion STAGE   tankctl's completion loads in bash, completes
                                    `tankctl s` to `setpoint status`, and offers
                                    every command and every option of each command
                                    that `tankctl --help-all` lists, and `tankctl mode`
                                    the control laws (hil/scripts/tank_names.py)

STAGE is a `cmake --install` tree (DESTDIR). Standard library only.
Exit status: 0 clean, 1 problems (each printed), 2 bad usage or tool missing.
"""
import os
import re
import shutil
import subprocess
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "hil", "scripts"))
import tank_names  # noqa: E402  (generated from the C++ tables)

OPTION = re.compile(r"(?<![\w-])(--[a-z][a-z0-9-]*)")


def run(argv, **kw):
    return subprocess.run(argv, capture_output=True, text=True, timeout=30, **kw)


def help_text(binary, flag="--help"):
    r = run([binary, flag])
    if r.returncode != 0:
        raise RuntimeError(f"{binary} {flag} exited {r.returncode}: {r.stderr}")
    return r.stdout


def full_help(binary):
    """--help-all where the binary has commands (it then lists their options too), else --help."""
    r = run([binary, "--help-all"])
    return r.stdout if r.returncode == 0 else help_text(binary)


def commands_of(help_out):
    """The subcommand names in CLI11's --help ("Subcommands:", then "  name  description")."""
    names = []
    lines = help_out.splitlines()
    if "Subcommands:" not in lines:
        return names
    for line in lines[lines.index("Subcommands:") + 1:]:
        m = re.match(r"^  (\S+)(\s|$)", line)
        if not m:
            break
        names.append(m.group(1))
    return names


def options_by_command(help_all):
    """{None: the global options, "cmd": its own options} from CLI11's --help-all, where each
    command's section starts with its name alone at column 0 after "Subcommands:"."""
    out = {None: set()}
    current = None
    in_commands = False
    for line in help_all.splitlines():
        if line == "Subcommands:":
            in_commands = True
            continue
        if in_commands and re.fullmatch(r"[a-z][a-z-]*", line):
            current = line
            out.setdefault(current, set())
            continue
        if in_commands and line and not line.startswith(" "):
            break  # the footer
        # Options are listed in the first column of their block; the description may name others.
        m = re.match(r"^\s*(?:-\w,)?(--[a-z][a-z0-9-]*)", line)
        if m:
            out[current].add(m.group(1))
    return out


def rendered(page):
    r = run(["mandoc", "-T", "ascii", "-O", "width=250", page])
    if r.returncode != 0:
        raise RuntimeError(f"mandoc {page}: {r.stderr}")
    return re.sub(r".\x08", "", r.stdout)


def check_pages(stage):
    problems = []
    bindir = os.path.join(stage, "usr/bin")
    mandir = os.path.join(stage, "usr/share/man")
    binaries = sorted(os.listdir(bindir))
    if not binaries:
        return [f"no binaries in {bindir}"]
    pages = []
    for name in binaries:
        found = [os.path.join(mandir, f"man{s}", f"{name}.{s}") for s in ("1", "8")]
        found = [p for p in found if os.path.isfile(p)]
        if not found:
            problems.append(f"{name}: no man page (share/man/man1/{name}.1 or man8/{name}.8) is installed")
            continue
        pages.append((name, found[0]))
    conf = os.path.join(mandir, "man5", "tankd.json.5")
    if not os.path.isfile(conf):
        problems.append("tankd.json(5) is not installed")
    for name, page in pages + ([("tankd.json", conf)] if os.path.isfile(conf) else []):
        lint = run(["mandoc", "-T", "lint", "-W", "warning", page])
        if lint.returncode != 0 or lint.stdout.strip() or lint.stderr.strip():
            problems.append(f"{os.path.relpath(page, stage)}: mandoc -T lint: {(lint.stdout + lint.stderr).strip()}")
    for name, page in pages:
        binary = os.path.join(bindir, name)
        text = rendered(page)
        words = set(re.findall(r"[\w.-]+", text))
        h = full_help(binary)
        for opt in sorted(set(OPTION.findall(h))):
            if opt not in words:
                problems.append(f"{name}: {opt} is in `{name} --help` but not in {os.path.basename(page)}")
        for cmd in commands_of(help_text(binary)):
            if cmd not in words:
                problems.append(f"{name}: command {cmd} is in `{name} --help` but not in {os.path.basename(page)}")
        v = run([binary, "--version"])
        if v.returncode != 0 or not re.fullmatch(rf"{re.escape(name)} \d+\.\d+\.\d+\n", v.stdout):
            problems.append(f"{name} --version: exit {v.returncode}, printed {v.stdout!r}")
        print(f"check_man: {name}: {os.path.relpath(page, stage)} checked against its "
              f"{len(set(OPTION.findall(h)))} options and {len(commands_of(help_text(binary)))} commands")
    return problems


def complete(script, words):
    """COMPREPLY for the command line `words` (the last one being completed)."""
    prog = (
        "source \"$1\"; shift; COMP_WORDS=(\"$@\"); COMP_CWORD=$(($# - 1)); COMP_LINE=\"$*\"; "
        "COMP_POINT=${#COMP_LINE}; _tankctl tankctl \"${COMP_WORDS[COMP_CWORD]}\" \"${COMP_WORDS[COMP_CWORD-1]}\"; "
        "printf '%s\\n' \"${COMPREPLY[@]}\""
    )
    r = run(["bash", "--norc", "--noprofile", "-c", prog, "bash", script] + words)
    if r.returncode != 0:
        raise RuntimeError(f"bash: completing {words}: {r.stderr}")
    return sorted(x for x in r.stdout.splitlines() if x)


def check_completion(stage):
    problems = []
    script = os.path.join(stage, "usr/share/bash-completion/completions/tankctl")
    if not os.path.isfile(script):
        return [f"{script} is not installed"]
    loads = run(["bash", "--norc", "--noprofile", "-c", "source \"$1\" && complete -p tankctl", "bash", script])
    if loads.returncode != 0 or "_tankctl" not in loads.stdout:
        return [f"the completion does not load: {loads.stdout}{loads.stderr}"]
    got = complete(script, ["tankctl", "s"])
    if got != ["setpoint", "status"]:
        problems.append(f"`tankctl s<TAB>` completes to {got}, expected ['setpoint', 'status']")
    tankctl = os.path.join(stage, "usr/bin/tankctl")
    commands = commands_of(help_text(tankctl))
    h = help_text(tankctl, "--help-all")
    offered = set(complete(script, ["tankctl", ""]))
    for c in commands:
        if c not in offered:
            problems.append(f"command {c} (tankctl --help-all) is not completed")
    for c in sorted(offered - set(commands)):
        problems.append(f"the completion offers {c}, which tankctl does not know")
    per = options_by_command(h)
    global_opts = per.get(None, set())
    top = set(complete(script, ["tankctl", "--"]))
    for o in sorted(global_opts - top):
        problems.append(f"global option {o} is not completed")
    for c in commands:
        offered_opts = set(complete(script, ["tankctl", c, "--"]))
        for o in sorted(per.get(c, set()) - offered_opts):
            problems.append(f"tankctl {c}: option {o} is not completed")
    got = complete(script, ["tankctl", "mode", ""])
    if got != sorted(tank_names.CONTROL_MODES):
        problems.append(f"`tankctl mode <TAB>` completes to {got}, expected {sorted(tank_names.CONTROL_MODES)}")
    print(f"check_man: the tankctl completion loads and covers {len(commands)} commands and their options")
    return problems


def main(argv):
    if len(argv) != 3 or argv[1] not in ("pages", "completion"):
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    if shutil.which("mandoc") is None and argv[1] == "pages":
        print("check_man: mandoc not found: apt-get install mandoc (make deps)", file=sys.stderr)
        return 2
    stage = argv[2]
    problems = check_pages(stage) if argv[1] == "pages" else check_completion(stage)
    for p in problems:
        print(f"check_man: {p}", file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
