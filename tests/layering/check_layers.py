#!/usr/bin/env python3
"""The layers point one way (docs/architecture.md).

Reads the targets from CMake's file API (the build tree's codemodel: each
library's sources, its HEADERS file set and its link dependencies) and the
#include lines of every file, then checks:

1. every library sits on the layer the table below gives it, and links only
   libraries on lower layers;
2. every project header ("tank/...") belongs to exactly one library, and a
   file includes only headers of its own library or of a library it links
   (directly or not);
3. no two top-level folders include each other, through any files (tests
   included): the folder graph has no cycle.

Usage: check_layers.py BUILD_DIR SOURCE_DIR
       check_layers.py --self-test BUILD_DIR SOURCE_DIR  (shows that 1-3 fire)
Standard library only.
"""
import glob
import json
import os
import re
import subprocess
import sys

# The layers, lowest first, and each library's layer come from the build
# tree's tank_layers.json, which the top CMakeLists.txt writes from
# TANK_LAYERS and each tank_library(... LAYER ...) call: declared once, there.
# A library links only libraries of lower layers; executables (on no layer)
# may link anything.
LAYERS = []  # [(layer, [library, ...])], filled by load_layers()


def load_layers(build):
    path = os.path.join(build, "tank_layers.json")
    if not os.path.exists(path):
        fail(f"{path} is missing: the top CMakeLists.txt writes it at configure time (re-run cmake)")
    with open(path) as f:
        doc = json.load(f)
    LAYERS[:] = [(layer, sorted(lib for lib, l in doc["libraries"].items() if l == layer)) for layer in doc["layers"]]


FOLDERS = ["control", "config", "drivers", "hil", "daemon", "tests"]
INCLUDE = re.compile(r'^\s*#\s*include\s*"(tank/[^"]+)"', re.M)


def fail(msg):
    print(f"check_layers: {msg}", file=sys.stderr)
    sys.exit(2)


def load_codemodel(build):
    pattern = os.path.join(build, ".cmake", "api", "v1", "reply", "index-*.json")
    if not glob.glob(pattern):
        # CMake answers a query written during configure only on its next run
        # (it reads the queries when it starts): regenerate once.
        print(f"check_layers: no file-API reply yet; running cmake {build} once to get it")
        subprocess.run(["cmake", build], check=True, stdout=subprocess.DEVNULL)
    replies = sorted(glob.glob(pattern))
    if not replies:
        fail(f"no CMake file-API reply in {build}/.cmake/api/v1/reply (the top CMakeLists.txt writes the query)")
    reply_dir = os.path.dirname(replies[-1])
    with open(replies[-1]) as f:
        index = json.load(f)
    cm = None
    for key, value in index["reply"].items():
        if key.startswith("codemodel-v2"):
            cm = value
    if cm is None:
        fail("the file-API reply has no codemodel-v2 (the query is written by the top CMakeLists.txt)")
    with open(os.path.join(reply_dir, cm["jsonFile"])) as f:
        codemodel = json.load(f)
    targets = {}
    for t in codemodel["configurations"][0]["targets"]:
        with open(os.path.join(reply_dir, t["jsonFile"])) as f:
            targets[t["id"]] = json.load(f)
    return codemodel["paths"]["source"], targets


def analyse(src, targets, extra_includes=None, extra_links=None):
    """Returns (problems, our targets, folder edges). extra_includes {file: [header]} and
    extra_links {library: [library]} are added to what the tree has (self-test)."""
    problems = []
    by_id = {tid: t for tid, t in targets.items()}
    rank = {}
    for i, (_, names) in enumerate(LAYERS):
        for n in names:
            rank[n] = i
    ours = {}  # target name -> target json, for targets with sources in the project's folders
    owner_of_file = {}
    owner_of_header = {}  # "tank/x/y.hpp" -> target name
    for t in by_id.values():
        paths = [s["path"] for s in t.get("sources", [])]
        if not any(p.split("/")[0] in FOLDERS[:-1] for p in paths):
            continue
        ours[t["name"]] = t
        for s in t.get("sources", []):
            p = s["path"]
            if os.path.isabs(p):
                continue  # generated or outside the tree
            if p in owner_of_file and owner_of_file[p] != t["name"]:
                problems.append(f"{p} belongs to two targets: {owner_of_file[p]} and {t['name']}")
            owner_of_file[p] = t["name"]
            # A header of the HEADERS file set (CMake 3.25's codemodel lists
            # them among the sources): included as the path below include/.
            if "/include/" in p and p.endswith((".hpp", ".h")):
                owner_of_header[p.split("/include/", 1)[1]] = t["name"]
    # 1. Libraries on their layer, linking only lower layers.
    deps = {}
    for name, t in ours.items():
        deps[name] = {by_id[d["id"]]["name"] for d in t.get("dependencies", []) if d["id"] in by_id}
        deps[name] |= set((extra_links or {}).get(name, []))
        if t["type"] == "EXECUTABLE":
            continue
        if name not in rank:
            problems.append(f"library {name} is on no layer: declare it with tank_library(... LAYER ...)")
            continue
        for d in sorted(deps[name]):
            if d in rank and rank[d] >= rank[name]:
                problems.append(f"library {name} (layer {LAYERS[rank[name]][0]}) links {d} "
                                f"(layer {LAYERS[rank[d]][0]}): a layer links only layers below it")

    def closure(name, seen=None):
        seen = set() if seen is None else seen
        for d in deps.get(name, ()):
            if d not in seen:
                seen.add(d)
                closure(d, seen)
        return seen

    # 2. Includes, and 3. the folder graph.
    folder_edges = {}
    files = []
    for folder in FOLDERS:
        for root, _, names in os.walk(os.path.join(src, folder)):
            for n in names:
                if n.endswith((".cpp", ".hpp", ".h", ".cc")):
                    files.append(os.path.relpath(os.path.join(root, n), src))
    extra_includes = extra_includes or {}
    for rel in sorted(set(files) | set(extra_includes)):
        includes = []
        if os.path.exists(os.path.join(src, rel)):
            with open(os.path.join(src, rel), errors="replace") as f:
                includes = INCLUDE.findall(f.read())
        includes += extra_includes.get(rel, [])
        top = rel.split("/")[0]
        me = owner_of_file.get(rel)
        if me is None and top != "tests" and rel.endswith((".hpp", ".h")) and "/include/" in rel:
            problems.append(f"{rel} is in no library's HEADERS file set (tank_headers() in its CMakeLists.txt)")
        allowed = None if me is None else closure(me) | {me}
        for h in includes:
            owner = owner_of_header.get(h)
            if owner is None:
                problems.append(f"{rel} includes {h}, which no library owns")
                continue
            hdr_top = ours[owner]["paths"]["source"].split("/")[0]
            if hdr_top != top:
                folder_edges.setdefault(top, set()).add(hdr_top)
            if allowed is not None and owner not in allowed:
                problems.append(f"{rel} ({me}) includes {h} of {owner}, which {me} does not link: "
                                f"{'an upward include' if rank.get(owner, 99) > rank.get(me, 99) else 'a missing dependency'}")
    # Folder cycles (depth-first search).
    state = {}

    def visit(node, path):
        state[node] = "open"
        for nxt in sorted(folder_edges.get(node, ())):
            if state.get(nxt) == "open":
                cycle = path[path.index(nxt):] + [nxt]
                problems.append("top-level folders include each other: " + " -> ".join(cycle))
            elif nxt not in state:
                visit(nxt, path + [nxt])
        state[node] = "done"

    for node in sorted(folder_edges):
        if node not in state:
            visit(node, [node])
    return problems, ours, folder_edges


def main(argv):
    self_test = "--self-test" in argv
    args = [a for a in argv[1:] if a != "--self-test"]
    if len(args) != 2:
        fail(__doc__.strip().splitlines()[-3])
    build, src = args
    load_layers(build)
    cm_src, targets = load_codemodel(build)
    if os.path.realpath(cm_src) != os.path.realpath(src):
        fail(f"{build} was configured from {cm_src}, not {src}")
    problems, ours, folder_edges = analyse(src, targets)
    if not self_test:
        for p in problems:
            print(p)
        libs = sum(1 for t in ours.values() if t["type"] != "EXECUTABLE")
        edges = ", ".join(f"{a} -> {b}" for a in sorted(folder_edges) for b in sorted(folder_edges[a]))
        if problems:
            print(f"check_layers: {len(problems)} problem(s)")
            return 1
        print(f"check_layers: {libs} libraries on {len(LAYERS)} layers, includes point down; folders: {edges}")
        return 0
    # Each injected defect must be reported; the clean tree must not be.
    if problems:
        print("\n".join(problems))
        print("check_layers --self-test: the tree itself has problems (run without --self-test)")
        return 1
    cases = [
        ("an upward include (control -> daemon)",
         {"control/include/tank/control/laws.hpp": ["tank/daemon/daemon.hpp"]}, "an upward include"),
        ("a folder cycle (config -> hil, hil -> config)",
         {"config/src/config.cpp": ["tank/hil/plant.hpp"]}, "top-level folders include each other"),
        ("an unowned header", {"drivers/src/driver.cpp": ["tank/drivers/no_such_header.hpp"]}, "which no library owns"),
    ]
    bad = 0
    cases.append(("a library linking a higher layer (config -> daemon)", {}, "a layer links only layers below it"))
    links = {"a library linking a higher layer (config -> daemon)": {"tank_config": ["tank_daemon"]}}
    for what, extra, expected in cases:
        found, _, _ = analyse(src, targets, extra, links.get(what))
        hit = [p for p in found if expected in p]
        print(f"{'caught' if hit else 'MISSED'}: {what}" + (f": {hit[0]}" if hit else ""))
        bad += 0 if hit else 1
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
