#!/usr/bin/env python3
"""The library's layers (docs/architecture.md) and the rule that no include runs back up.

Each folder of include/ddem/ and src/ is a layer; a file may include headers of its own layer
and of the layers listed before it, never of a later one. apps/ and tests/ may include anything.
The generated build description ddem/version.hpp (cmake/version.hpp.in) belongs to no layer and
may be included by every one (the provenance of results, io/provenance.cpp, needs it).
Exit 0 if the rule holds, 1 with every offending include listed otherwise.
"""
import argparse
import pathlib
import re
import sys

LAYERS = ["core", "laws", "neighbor", "parallel", "io", "specimen", "analysis", "solver", "run"]
INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.M)
GENERATED = {"ddem/version.hpp"}


def layer_of_include(name):
    """Layer of an included header: ddem/<layer>/x.hpp (public) or <layer>/x.hpp (src/)."""
    parts = name.split("/")
    if parts[0] == "ddem":
        parts = parts[1:]
    return parts[0] if len(parts) == 2 and parts[0] in LAYERS else None


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--source", required=True, help="repository root")
    args = ap.parse_args()
    root = pathlib.Path(args.source)
    rank = {name: i for i, name in enumerate(LAYERS)}
    problems, files = [], 0
    for base in (root / "include" / "ddem", root / "src"):
        for entry in sorted(base.iterdir()):
            if entry.is_file():
                problems.append(f"{entry.relative_to(root)}: outside every layer folder")
                continue
            if entry.name not in rank:
                problems.append(f"{entry.relative_to(root)}: folder is not a layer {LAYERS}")
                continue
            for path in sorted(entry.rglob("*.[ch]pp")):
                files += 1
                for target in INCLUDE.findall(path.read_text()):
                    layer = layer_of_include(target)
                    if target in GENERATED:
                        continue
                    if layer is None:
                        if target.startswith("ddem/") or "/" not in target:
                            problems.append(f"{path.relative_to(root)}: includes \"{target}\", "
                                            "which is in no layer")
                        continue
                    if rank[layer] > rank[entry.name]:
                        problems.append(f"{path.relative_to(root)} ({entry.name}) includes "
                                        f"\"{target}\" ({layer}): runs back up a layer")
    if files < 20:
        problems.append(f"only {files} source files found under {root}: wrong --source?")
    for p in problems:
        print("test_layers:", p)
    print(f"test_layers: {files} files, layers {' < '.join(LAYERS)}: "
          f"{'OK' if not problems else f'{len(problems)} problems'}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
