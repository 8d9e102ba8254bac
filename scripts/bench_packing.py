#!/usr/bin/python3
"""Packing benchmark: `ddem generate` of one packing on several rank counts, alternately.

  bench_packing.py [--count 1000000] [--porosity 0.40] [--ranks 1,2] [--repeats 1]
                   [--out bench-packing-out] [--ddem PATH] [--mpirun mpirun] [--quick]

Generates the packing of examples/bench/packing_box.yaml (uniform radii 0.8-1.2 mm) with
--count particles in the cube whose edge gives --porosity:

  mpirun -n P ddem generate packing_box.yaml --out OUT/np<P>_r<k>.h5 --quiet
         --set specimen.packing.count=N --set specimen.packing.box.max=[L,L,L]

for every P of --ranks in turn, --repeats times (oversubscribed where P exceeds the cores). The
time is ddem's own (the "(T s on P ranks)" of its statistics line: the packing and the
statistics), the wall time of the launch is kept beside it. Since a packing is generated on all
ranks with the same bits on any rank count, the script also checks that every file holds the
same positions and radii, bit for bit, and fails if not.

Prints, and writes to OUT/packing.md and OUT/packing.csv, one row per rank count: the minimum
and median time over the repeats, the speed-up and the parallel efficiency against the smallest
P, and whether the bits equal the first file's. --quick: 5,000 particles, ranks 1,2, one repeat
(a check that the pipeline works; its figures mean nothing).

Exit status: 0 done; 2 bad arguments, a program missing, a failed run or packings that differ.
"""
import argparse
import datetime
import hashlib
import math
import os
import re
import statistics
import sys

from ddem import fail, main_guard, make_dir, say
from ddem.common import write_csv
from ddem.runner import (find_program, mpi_env, mpirun_prefix, physical_cores, rank_counts,
                         run_checked)

PROG = os.path.basename(sys.argv[0])
REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCENARIO = os.path.join(REPO, "examples", "bench", "packing_box.yaml")
TOOK = re.compile(r"^ddem generate: .*\(([0-9.]+) s on (\d+) ranks?\)$", re.M)
R_MIN, R_MAX = 0.8e-3, 1.2e-3  # the scenario's uniform radii, m


def parse_args(argv):
    ap = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n")[0])
    ap.add_argument("--count", type=int, default=1_000_000, help="particles, default 1e6")
    ap.add_argument("--porosity", type=float, default=0.40, help="target porosity, default 0.40")
    ap.add_argument("--ranks", default="1,2", help="rank counts, comma-separated, default 1,2")
    ap.add_argument("--repeats", type=int, default=1, help="alternating repeats, default 1")
    ap.add_argument("--out", default="bench-packing-out", help="output directory")
    ap.add_argument("--ddem", default=None, help="ddem program, default build/ddem")
    ap.add_argument("--mpirun", default="mpirun", help="mpirun program, default mpirun")
    ap.add_argument("--quick", action="store_true", help="5,000 particles, one repeat")
    a = ap.parse_args(argv)
    if a.quick:
        a.count, a.repeats, a.ranks = 5000, 1, "1,2"
    a.rank_list = rank_counts(a.ranks, "--ranks")
    if not 100 <= a.count <= 20_000_000:
        fail(f"--count: expected an integer in [100, 2e7] (ddem's packing limit), got {a.count}")
    if not 0.3 < a.porosity < 0.9:
        fail(f"--porosity: expected a number in (0.3, 0.9), got {a.porosity}")
    if a.repeats < 1:
        fail(f"--repeats: expected an integer >= 1, got {a.repeats}")
    return a


def cube_edge(count, porosity):
    """Edge (m) of the cube that `count` spheres of the uniform radii fill to `porosity`."""
    mean_r3 = (R_MAX ** 4 - R_MIN ** 4) / (4 * (R_MAX - R_MIN))  # E[r^3], uniform r
    solid = count * 4.0 / 3.0 * math.pi * mean_r3
    return (solid / (1.0 - porosity)) ** (1.0 / 3.0)


def content_digest(path):
    """SHA-256 of the position and radius datasets of a particle file (their bytes)."""
    import h5py  # noqa: PLC0415 (only here: the rest runs without h5py)
    h = hashlib.sha256()
    with h5py.File(path, "r") as f:
        for name in ("position", "radius"):
            h.update(f[name][()].tobytes())
    return h.hexdigest()


def run_once(a, ddem, mpirun, out, ranks, k, edge):
    path = os.path.join(out, f"np{ranks}_r{k}.h5")
    if os.path.exists(path):
        os.remove(path)  # a failed run must not leave an old file behind
    cmd = mpirun_prefix(mpirun, ranks, oversubscribe=ranks > physical_cores()) + [
        ddem, "generate", SCENARIO, "--out", path, "--quiet",
        "--set", f"specimen.packing.count={a.count}",
        "--set", f"specimen.packing.box.max=[{edge!r},{edge!r},{edge!r}]"]
    proc, wall = run_checked(cmd, mpi_env(), f"the packing on {ranks} rank(s)")
    m = TOOK.search(proc.stdout)
    if not m or int(m.group(2)) != ranks:
        fail(f"ddem generate on {ranks} rank(s) printed no '(T s on {ranks} ranks)' line: is "
             "--mpirun the MPI that ddem was built with?")
    return {"ranks": ranks, "repeat": k, "seconds": float(m.group(1)), "wall": wall,
            "digest": content_digest(path)}


def table(a, runs, edge):
    base_p = min(a.rank_list)
    by_p = {p: [r for r in runs if r["ranks"] == p] for p in a.rank_list}
    first = runs[0]["digest"]
    base = min(r["seconds"] for r in by_p[base_p])
    rows = []
    for p in sorted(by_p):
        t = [r["seconds"] for r in by_p[p]]
        best = min(t)
        rows.append({"ranks": p, "repeats": len(t), "min_s": best, "median_s": statistics.median(t),
                     "speedup": base / best, "efficiency": base * base_p / (best * p),
                     "same_bits": all(r["digest"] == first for r in by_p[p])})
    lines = [f"Packing benchmark, {datetime.date.today().isoformat()}: {a.count:,} particles, "
             f"porosity {a.porosity}, cube edge {edge * 1e3:.2f} mm (`{PROG}`)", "",
             "| ranks | repeats | min (s) | median (s) | speed-up | efficiency | same bits |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['ranks']} | {r['repeats']} | {r['min_s']:.1f} | {r['median_s']:.1f} | "
                     f"{r['speedup']:.2f} | {r['efficiency']:.0%} | "
                     f"{'yes' if r['same_bits'] else 'NO'} |")
    return rows, "\n".join(lines)


def main():
    a = parse_args(sys.argv[1:])
    ddem = find_program(a.ddem or os.path.join(REPO, "build", "ddem"), "ddem", "--ddem")
    mpirun = find_program(a.mpirun, "mpirun", "--mpirun")
    out = make_dir(os.path.abspath(a.out))
    edge = cube_edge(a.count, a.porosity)
    runs = []
    for k in range(a.repeats):
        for p in a.rank_list:
            r = run_once(a, ddem, mpirun, out, p, k, edge)
            say(f"  {p} rank(s), repeat {k + 1}: {r['seconds']:.1f} s")
            runs.append(r)
    rows, text = table(a, runs, edge)
    with open(os.path.join(out, "packing.md"), "w") as f:
        f.write(text + "\n")
    header = ["ranks", "repeats", "min_s", "median_s", "speedup", "efficiency", "same_bits"]
    write_csv(os.path.join(out, "packing.csv"), header,
              [[r["ranks"], r["repeats"], f"{r['min_s']:.3f}", f"{r['median_s']:.3f}",
                f"{r['speedup']:.4f}", f"{r['efficiency']:.4f}", int(r["same_bits"])]
               for r in rows])
    say(text)
    if not all(r["same_bits"] for r in rows):
        fail("the packings differ between rank counts (they must be bitwise identical)")


if __name__ == "__main__":
    main_guard(main)
