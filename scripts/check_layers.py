#!/usr/bin/env python3
"""Checks the include direction of the library's modules (docs/DESIGN.md §13).

    check_layers.py [--root DIR]    check DIR/src and DIR/include/bodyshape (default: this repo)
    check_layers.py --self-test     check that a tree with an upward include is reported

The modules are the folders under src/ and include/bodyshape/, in layers from the bottom up
(LAYERS below). A file of a module may include headers of its own layer and of the layers
below, never of a layer above: `#include "bodyshape/<module>/..."` (public headers) and
`#include "<module>/..."` (private headers under src/) are checked; an include without a module
folder ("model_file.h") is the module's own. A folder that is not in LAYERS is an error too, so
a new module gets its place in the order when it is added. apps/, tests/ and bench/ sit on top
and may include anything.

Prints every violation as `file:line: ...` and exits 1 if there is any, 0 otherwise (Python 3
standard library only).
"""

import argparse
import os
import re
import sys
import tempfile

# Bottom first; the modules of one layer may include each other.
LAYERS = [
    ["core"],
    ["io", "mesh", "render"],
    ["geodesic", "skeleton", "landmarks", "shape_space"],
    ["measure"],
    ["synth"],
    ["model"],
    ["fit"],
    ["sscape"],
    ["train"],
    ["eval", "report"],
]

LAYER_OF = {m: i for i, layer in enumerate(LAYERS) for m in layer}
SOURCE_SUFFIXES = (".h", ".hpp", ".cpp", ".cc", ".in")
INCLUDE = re.compile(r'^\s*#\s*include\s*[<"](?:bodyshape/)?([A-Za-z0-9_]+)/[^">]*[">]')


def module_roots(root):
    """(folder, label) of the two trees whose first-level folders are modules."""
    return [
        (os.path.join(root, "src"), "src"),
        (os.path.join(root, "include", "bodyshape"), "include/bodyshape"),
    ]


def check(root):
    """The list of violations (strings) in the tree at `root`."""
    problems = []
    found_any = False
    for base, label in module_roots(root):
        if not os.path.isdir(base):
            problems.append(f"{label}: folder missing under {root}")
            continue
        for entry in sorted(os.listdir(base)):
            path = os.path.join(base, entry)
            if not os.path.isdir(path):
                if entry.endswith(SOURCE_SUFFIXES):
                    problems.append(f"{label}/{entry}: a file outside every module folder")
                continue
            if entry not in LAYER_OF:
                problems.append(
                    f"{label}/{entry}/: module '{entry}' is not in the layer order "
                    f"(scripts/check_layers.py LAYERS, docs/DESIGN.md §13)")
                continue
            for dirpath, _, files in os.walk(path):
                for name in sorted(files):
                    if not name.endswith(SOURCE_SUFFIXES):
                        continue
                    found_any = True
                    problems += check_file(os.path.join(dirpath, name), entry, root)
    if not found_any:
        problems.append(f"no source files found under {root}/src or {root}/include/bodyshape")
    return problems


def check_file(path, module, root):
    problems = []
    rel = os.path.relpath(path, root)
    with open(path, encoding="utf-8", errors="replace") as f:
        for number, line in enumerate(f, 1):
            m = INCLUDE.match(line)
            if not m:
                continue
            target = m.group(1)
            if target not in LAYER_OF:
                continue  # a system or third-party header with a folder (Eigen/Core, nlohmann/...)
            if LAYER_OF[target] > LAYER_OF[module]:
                problems.append(
                    f"{rel}:{number}: module '{module}' (layer {LAYER_OF[module]}) includes "
                    f"'{target}' (layer {LAYER_OF[target]}), a higher module: "
                    f"{line.strip()}")
    return problems


def self_test():
    """A tree with one include downwards, one within a layer and one upwards: exactly the upward
    one (and an unknown module) must be reported."""
    with tempfile.TemporaryDirectory() as root:
        def write(rel, text):
            path = os.path.join(root, rel)
            os.makedirs(os.path.dirname(path), exist_ok=True)
            with open(path, "w", encoding="utf-8") as f:
                f.write(text)

        write("include/bodyshape/core/error.h", "#pragma once\n#include <string>\n")
        write("include/bodyshape/mesh/mesh.h", '#include "bodyshape/core/error.h"\n')
        write("src/io/obj.cpp", '#include "bodyshape/mesh/mesh.h"\n#include "io/parse_util.h"\n')
        write("src/mesh/mesh.cpp", '#include <Eigen/Core>\n#include "local.h"\n')
        write("src/measure/m.cpp", '// x\n  #include "bodyshape/fit/pipeline.h"\n')
        write("src/bogus/b.cpp", '#include "bodyshape/core/error.h"\n')
        problems = check(root)
    expected = [
        "src/bogus/: module 'bogus' is not in the layer order",
        "src/measure/m.cpp:2: module 'measure' (layer 3) includes 'fit' (layer 6)",
    ]
    ok = len(problems) == len(expected) and all(
        p.startswith(e) for p, e in zip(sorted(problems), sorted(expected)))
    if not ok:
        print("check_layers self-test FAILED; expected:", *expected, "got:", *problems, sep="\n  ")
        return 1
    print("check_layers self-test: the upward include and the unknown module are reported")
    return 0


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    repo = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    parser.add_argument("--root", default=repo,
                        help="repository root (default: the one holding this script)")
    parser.add_argument("--self-test", action="store_true",
                        help="check the checker on a generated tree with a violation")
    args = parser.parse_args()
    if args.self_test:
        return self_test()
    problems = check(args.root)
    for p in problems:
        print(p)
    if problems:
        order = " → ".join(", ".join(layer) for layer in LAYERS)
        print(f"check_layers: {len(problems)} problem(s); the order, lowest first: {order}")
        return 1
    print("check_layers: every include of src/ and include/bodyshape/ follows the module order")
    return 0


if __name__ == "__main__":
    sys.exit(main())
