#!/usr/bin/env python3
"""Every C++ source of the project is formatted as .clang-format says.

Runs `clang-format --dry-run --Werror` on the .cpp and .hpp files under src/, include/, apps/
and tests/ (clang-format 14, Debian's, installed by scripts/install-deps.sh). Exit 0 if all are
formatted, 1 with the offenders listed (fix: `clang-format -i FILE`), 2 if clang-format is
missing.
"""
import argparse
import pathlib
import shutil
import subprocess
import sys


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--source", required=True, help="the project's top directory")
    ap.add_argument("--clang-format", default="clang-format")
    args = ap.parse_args()
    exe = shutil.which(args.clang_format)
    if exe is None:
        print(f"test_format.py: {args.clang_format} not found (scripts/install-deps.sh installs it)")
        return 2
    root = pathlib.Path(args.source)
    files = sorted(p for d in ("src", "include", "apps", "tests") for ext in ("*.cpp", "*.hpp")
                   for p in (root / d).rglob(ext))
    if not files:
        print(f"test_format.py: no C++ sources under {root}")
        return 2
    bad = []
    for f in files:
        proc = subprocess.run([exe, "--dry-run", "--Werror", "--style=file", str(f)],
                              cwd=root, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        if proc.returncode != 0:
            first = next((l for l in proc.stderr.splitlines() if "warning" in l or "error" in l), "")
            bad.append(f"{f.relative_to(root)}: {first}")
    for b in bad:
        print(b)
    print(f"{len(files)} files, {len(bad)} not formatted" + (" (clang-format -i FILE)" if bad else ""))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
