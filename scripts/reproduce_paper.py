#!/usr/bin/python3
"""Reproduce the paper (Rojek, Nosewicz & Thoeni, IJNME 2021) section by section.

  reproduce_paper.py [--quick] [--only SECTION[,SECTION...]] [--out DIR] [--np N] [--jobs J]
                     [--ddem PATH] [--mpiexec PATH] [--publish] [--list] [--verbose]

Sections (scripts/reproduce/<name>.py, run in this order; --list prints them): Table 1 and
Section 5.1 (table1), Table 2 packings (table2), Section 5.2 micro-macro (section52), Section 5.2
failure of specimens 1 and 2, Figs. 14-18 (failure), Section 6 stability (section6). Each
section works in DIR/<section>/ (DIR default build/reproduce), reuses every run that finished
before (the script is meant to be interrupted and started again: full-size runs take hours on a
workstation), writes DIR/<section>/results.json with the numbers docs/validation.md quotes, and
checks what it found against the paper or a closed form, with stated tolerances. Figures go to DIR/figures, or to docs/figures with --publish.

--quick runs a CI-sized subset of every section (a few minutes; the CTest
scripts_reproduce_paper_quick). The exit status is 0 when every check passed, 1 when a check
failed or a section could not run, 2 for bad options.
"""
import argparse
import importlib
import pathlib
import pkgutil
import shutil
import sys
import time
import traceback

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import reproduce  # noqa: E402
from reproduce.common import Context  # noqa: E402


def sections():
    mods = []
    for info in pkgutil.iter_modules(reproduce.__path__):
        if info.name == "common":
            continue
        mod = importlib.import_module(f"reproduce.{info.name}")
        if all(hasattr(mod, a) for a in ("NAME", "TITLE", "ORDER", "run")):
            mods.append(mod)
    return sorted(mods, key=lambda m: m.ORDER)


def parse_args(mods):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="the CI-sized subset")
    ap.add_argument("--only", help="comma-separated sections: " + ", ".join(m.NAME for m in mods))
    ap.add_argument("--out", default=str(HERE.parent / "build" / "reproduce"))
    ap.add_argument("--np", type=int, default=2, help="MPI ranks per run (default 2)")
    ap.add_argument("--jobs", type=int, default=1, help="runs side by side (default 1)")
    ap.add_argument("--ddem", default=str(HERE.parent / "build" / "ddem"))
    ap.add_argument("--mpiexec", default=shutil.which("mpirun") or "mpirun")
    ap.add_argument("--publish", action="store_true", help="figures into docs/figures")
    ap.add_argument("--list", action="store_true", help="list the sections and exit")
    ap.add_argument("--verbose", action="store_true", help="print every command")
    args = ap.parse_args()
    names = {m.NAME for m in mods}
    if args.only:
        wanted = [s.strip() for s in args.only.split(",") if s.strip()]
        bad = [s for s in wanted if s not in names]
        if bad or not wanted:
            ap.error(f"--only: unknown section(s) {', '.join(bad) or '(none given)'}; "
                     f"expected some of: {', '.join(sorted(names))}")
        args.only = set(wanted)
    if args.np < 1 or args.jobs < 1:
        ap.error("--np and --jobs must be at least 1")
    if not args.list and not pathlib.Path(args.ddem).is_file():
        ap.error(f"--ddem: '{args.ddem}' does not exist (build ddem first: cmake --build build)")
    return args


def main():
    mods = sections()
    args = parse_args(mods)
    if args.list:
        for m in mods:
            print(f"{m.NAME:12s} {m.TITLE}")
        return 0
    repo = HERE.parent
    out = pathlib.Path(args.out).resolve() / ("quick" if args.quick else "full")
    figures = repo / "docs" / "figures" if args.publish else out / "figures"
    failed_sections, all_checks = [], []
    for m in mods:
        if args.only and m.NAME not in args.only:
            continue
        ctx = Context(m.NAME, out / m.NAME, repo, pathlib.Path(args.ddem).resolve(),
                      args.mpiexec, args.np, args.jobs, args.quick, figures, args.verbose)
        ctx.log(f"{m.TITLE} ({'quick' if args.quick else 'full'}) in {ctx.out}")
        t0 = time.monotonic()
        try:
            checks = m.run(ctx)
        except Exception as e:  # noqa: BLE001 - one section's failure must not stop the others
            ctx.log(f"could not run: {e}")
            if args.verbose:
                traceback.print_exc()
            failed_sections.append(m.NAME)
            continue
        for c in checks:
            ctx.log(f"{'ok  ' if c.passed else 'FAIL'} {c.name}: {c.detail}")
        passed = sum(c.passed for c in checks)
        ctx.log(f"{passed} of {len(checks)} checks passed in {time.monotonic() - t0:.0f} s")
        if not checks:
            ctx.log("no checks: a section must check what it reproduces")
            failed_sections.append(m.NAME)
        all_checks += [(m.NAME, c) for c in checks]
    bad = [(s, c) for s, c in all_checks if not c.passed]
    print(f"reproduce_paper: {len(all_checks) - len(bad)} of {len(all_checks)} checks passed"
          + (f"; sections that could not run: {', '.join(failed_sections)}"
             if failed_sections else ""))
    for s, c in bad:
        print(f"  FAILED [{s}] {c.name}: {c.detail}")
    return 0 if not bad and not failed_sections else 1


if __name__ == "__main__":
    sys.exit(main())
