#!/usr/bin/python3
"""Peer comparison: ddem against LAMMPS per particle-step on the same bonded lattice.

  bench_peers.py [--n 50] [--steps 200] [--repeats 5] [--ranks 1] [--out bench-peers-out]
                 [--cases fcc[,packing]] [--specimen FILE] [--case-ranks 1,2] [--fcc-n 32]
                 [--ddem-bench PATH] [--lmp lmp] [--mpirun mpirun] [--quick]

Runs, alternately and --repeats times (so a drift of a shared machine spreads over both codes):

  LAMMPS  lmp -in examples/bench/lammps_sc_lattice.in -var n N -var steps S
          (Debian `lammps`: gran/hooke/history, fix nve/sphere; n^3 spheres, 1% overlap,
          3 contacts per particle)
  ddem    ddem_bench --n N --steps S --mode rigid, then --mode deformable
          (the same n^3 simple-cubic lattice, bonded, 3 contacts per particle)

each under `mpirun -n RANKS` (oversubscribed when RANKS exceeds the cores). The time per
particle-step is the timed loop's wall time x RANKS / (particles x steps), in microseconds
(core time: comparable across rank counts): LAMMPS's "Loop time of T on P procs for S steps with
M atoms" line, ddem_bench's BENCH line (step_us x ranks).

Prints, and writes to OUT/peers.md and OUT/peers.csv, one row per code and mode with the minimum
and the median over the repeats, and the ratio LAMMPS / ddem of each (> 1: ddem is faster),
headed by the date, the machine (CPU model, cores) and the ddem commit. OUT/runs.csv keeps every
single measurement.

Then ddem alone on the other lattices of issue 17 (LAMMPS's deck is the simple-cubic one only):
--cases fcc (a face-centred cubic lattice, --fcc-n sites per edge: n^3 + 3 n (n - 1)^2
particles, 125,024 at the default 32) and packing
(ddem_bench --specimen FILE, a particle file such as a dense packing from `ddem generate`), each
rigid and deformable on every rank count of --case-ranks, --repeats times alternating. OUT/cases.md
and OUT/cases.csv: per case, mode and rank count the min and median core microseconds per
particle-step, the core ns per stored pair-step of the median, the median per-phase figures (rank 0's phase
timers, wall microseconds per particle-step) and the bytes per particle; OUT/case_runs.jsonl every
BENCH record. --cases none skips them.

--quick: n 12, 20 steps, 2 repeats, FCC with 5 sites per edge (a check that the pipeline works; its
figures mean nothing).

Exit status: 0 done; 2 bad arguments, a program missing or a failed run.
"""
import argparse
import datetime
import json
import os
import platform
import re
import statistics
import subprocess
import sys

from ddem import fail, main_guard, make_dir, note, say
from ddem.common import write_csv
from ddem.runner import (find_program, mpi_env, mpirun_prefix, physical_cores, rank_counts,
                         run_checked)

PROG = os.path.basename(sys.argv[0])
REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DECK = os.path.join(REPO, "examples", "bench", "lammps_sc_lattice.in")
CASES = ("fcc", "packing")
PHASES = ("integrate", "halo", "neighbor", "contact", "wall", "strain", "loads", "solve")
LOOP = re.compile(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms")


def parse_args(argv):
    ap = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=50, help="lattice edge (n^3 particles), default 50")
    ap.add_argument("--steps", type=int, default=200, help="timed steps, default 200")
    ap.add_argument("--repeats", type=int, default=5, help="alternating repeats, default 5")
    ap.add_argument("--ranks", type=int, default=1, help="MPI ranks of every run, default 1")
    ap.add_argument("--out", default="bench-peers-out", help="output directory")
    ap.add_argument("--ddem-bench", default=None,
                    help="ddem_bench program (default: build/ddem_bench, else on PATH)")
    ap.add_argument("--lmp", default="lmp", help="LAMMPS program, default lmp")
    ap.add_argument("--mpirun", default="mpirun", help="mpirun program, default mpirun")
    ap.add_argument("--cases", default="fcc",
                    help="ddem-only cases after the comparison: fcc, packing (needs --specimen), "
                         "comma-separated, or none; default fcc")
    ap.add_argument("--specimen", help="particle file of the packing case")
    ap.add_argument("--case-ranks", default="1,2", help="rank counts of the cases, default 1,2")
    ap.add_argument("--fcc-n", type=int, default=32, help="FCC sites per edge, default 32")
    ap.add_argument("--quick", action="store_true", help="n 12, 20 steps, 2 repeats, FCC n 5")
    a = ap.parse_args(argv)
    if a.quick:
        a.n, a.steps, a.repeats, a.fcc_n = 12, 20, 2, 5
    a.cases = [] if a.cases == "none" else [c for c in a.cases.split(",") if c]
    for c in a.cases:
        if c not in CASES:
            fail(f"--cases: unknown case '{c}' (expected fcc, packing or none)")
    if "packing" in a.cases and not a.specimen:
        fail("--cases packing needs --specimen FILE (a particle file, e.g. from ddem generate)")
    if a.specimen and not os.path.isfile(a.specimen):
        fail(f"--specimen: no such file '{a.specimen}'")
    a.case_ranks = rank_counts(a.case_ranks, "--case-ranks")
    if a.fcc_n < 2:
        fail(f"--fcc-n must be >= 2, got {a.fcc_n}")
    for name in ("n", "steps", "repeats", "ranks"):
        if getattr(a, name) < 1 or (name == "n" and a.n < 2):
            fail(f"--{name} must be {'>= 2' if name == 'n' else '>= 1'}, got {getattr(a, name)}")
    return a


def default_bench():
    built = os.path.join(REPO, "build", "ddem_bench")
    return built if os.path.isfile(built) else "ddem_bench"


def lammps_figure(stdout):
    """us per particle-step (core time) from LAMMPS's Loop time line."""
    m = LOOP.search(stdout)
    if not m:
        fail("LAMMPS printed no 'Loop time of ...' line; output tail:\n" + stdout[-2000:])
    seconds, procs, steps, atoms = float(m[1]), int(m[2]), int(m[3]), int(m[4])
    return seconds * procs / (steps * atoms) * 1e6, atoms


def ddem_figure(stdout):
    """(us per particle-step core time, the BENCH record) from ddem_bench's BENCH line."""
    for line in stdout.splitlines():
        if line.startswith("BENCH "):
            rec = json.loads(line[len("BENCH "):])
            return rec["step_us"] * rec["ranks"], rec
    fail("ddem_bench printed no BENCH line; output tail:\n" + stdout[-2000:])


def machine():
    model = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return f"{model}, {os.cpu_count()} CPUs ({physical_cores()} physical cores), {platform.node()}"


def commit():
    try:
        out = subprocess.run(["git", "-C", REPO, "describe", "--always", "--dirty"],
                             stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        return out.stdout.strip() or "unknown"
    except OSError:
        return "unknown"


def measure(a, bench, lmp, mpirun, env):
    """Every single measurement: (code, mode, repeat, us per particle-step, particles)."""
    prefix = mpirun_prefix(mpirun, a.ranks, oversubscribe=a.ranks > physical_cores())
    rows = []
    for k in range(a.repeats):
        proc, _ = run_checked(prefix + [lmp, "-in", DECK, "-var", "n", str(a.n), "-var",
                                        "steps", str(a.steps), "-log", "none"], env, "LAMMPS")
        us, atoms = lammps_figure(proc.stdout)
        rows.append(("LAMMPS", "rigid", k, us, atoms))
        note(f"repeat {k + 1}/{a.repeats}: LAMMPS {us:.4f} us")
        for mode in ("rigid", "deformable"):
            proc, _ = run_checked(prefix + [bench, "--n", str(a.n), "--steps", str(a.steps),
                                            "--mode", mode], env, "ddem_bench")
            us, rec = ddem_figure(proc.stdout)
            rows.append(("ddem", mode, k, us, rec["particles"]))
            note(f"repeat {k + 1}/{a.repeats}: ddem {mode} {us:.4f} us")
    return rows


def case_args(a, case):
    if case == "fcc":
        return ["--lattice", "fcc", "--n", str(a.fcc_n)]
    return ["--specimen", a.specimen]


def measure_cases(a, bench, mpirun, env):
    """ddem_bench on the other cases: every BENCH record, with the case and the repeat."""
    records = []
    for k in range(a.repeats):
        for case in a.cases:
            for ranks in a.case_ranks:
                prefix = mpirun_prefix(mpirun, ranks, oversubscribe=ranks > physical_cores())
                for mode in ("rigid", "deformable"):
                    proc, _ = run_checked(prefix + [bench, *case_args(a, case), "--steps",
                                                    str(a.steps), "--mode", mode], env,
                                          "ddem_bench")
                    us, rec = ddem_figure(proc.stdout)
                    rec.update(case=case, repeat=k, core_us=us)
                    records.append(rec)
                    note(f"repeat {k + 1}/{a.repeats}: ddem {case} {mode} {ranks} rank(s) "
                         f"{us:.4f} us")
    return records


def report_cases(a, records):
    """cases.md text and cases.csv rows: per (case, mode, ranks) min and median of the repeats."""
    head = ["ddem on the other lattices, the same day and machine; core microseconds per "
            "particle-step (min, median of the repeats), core ns per stored pair-step (of the median) "
            "and the per-phase figures (rank 0's timers, wall microseconds per particle-step) as medians.",
            "",
            "| case | mode | ranks | particles | pairs/particle | min (us) | median (us) | "
            "ns per pair-step | " + " | ".join(PHASES) + " | bytes/particle |",
            "|---|---|---|---|---|---|---|---|" + "---|" * len(PHASES) + "---|"]
    rows = []
    keys = []
    for r in records:
        key = (r["case"], r["mode"], r["ranks"])
        if key not in keys:
            keys.append(key)
    for key in keys:
        mine = [r for r in records if (r["case"], r["mode"], r["ranks"]) == key]
        core = [r["core_us"] for r in mine]
        # Core ns per stored pair-step (the pairs a cut shares are stored on both ranks).
        ns = 1e3 * statistics.median(core) / mine[0]["contacts_per_particle"]
        phases = [statistics.median(r["phase_us"].get(ph, 0.0) for r in mine) for ph in PHASES]
        first = mine[0]
        head.append(f"| {key[0]} | {key[1]} | {key[2]} | {first['particles']} | "
                    f"{first['contacts_per_particle']:.2f} | {min(core):.4f} | "
                    f"{statistics.median(core):.4f} | {ns:.1f} | "
                    + " | ".join(f"{v:.4f}" for v in phases) +
                    f" | {first['bytes_per_particle']:.0f} |")
        rows.append([*key, first["particles"], f"{first['contacts_per_particle']:.4f}",
                     f"{min(core):.6g}", f"{statistics.median(core):.6g}", f"{ns:.6g}",
                     *[f"{v:.6g}" for v in phases], f"{first['bytes_per_particle']:.6g}"])
    return "\n".join(head) + "\n", rows


def summarise(rows):
    """{(code, mode): (min, median, particles)}."""
    out = {}
    for key in (("LAMMPS", "rigid"), ("ddem", "rigid"), ("ddem", "deformable")):
        mine = [r for r in rows if (r[0], r[1]) == key]
        values = [r[3] for r in mine]
        out[key] = (min(values), statistics.median(values), mine[0][4])
    return out


def report(a, summary):
    lmp_min, lmp_med, _ = summary[("LAMMPS", "rigid")]
    head = [f"Peer comparison, {datetime.date.today().isoformat()}: {machine()}; ddem "
            f"{commit()}; {a.n}^3 = {a.n ** 3} particles, {a.steps} steps, {a.repeats} "
            f"alternating repeats, {a.ranks} rank(s). Core microseconds per particle-step.",
            "",
            "| code | particles | min (us) | median (us) | LAMMPS / ddem (min) | LAMMPS / ddem "
            "(median) |",
            "|---|---|---|---|---|---|"]
    csv_rows = []
    for (code, mode), (mn, med, particles) in summary.items():
        label = "LAMMPS gran/hooke/history" if code == "LAMMPS" else f"ddem {mode}"
        ratio_min = lmp_min / mn
        ratio_med = lmp_med / med
        head.append(f"| {label} | {particles} | {mn:.4f} | {med:.4f} | {ratio_min:.2f} | "
                    f"{ratio_med:.2f} |")
        csv_rows.append([code, mode, particles, a.steps, a.repeats, a.ranks, f"{mn:.6g}",
                         f"{med:.6g}", f"{ratio_min:.4f}", f"{ratio_med:.4f}"])
    return "\n".join(head) + "\n", csv_rows


def main():
    a = parse_args(sys.argv[1:])
    bench = find_program(a.ddem_bench or default_bench(), "ddem_bench", "--ddem-bench")
    lmp = find_program(a.lmp, "LAMMPS", "--lmp (Debian package lammps)")
    mpirun = find_program(a.mpirun, "mpirun", "--mpirun")
    if not os.path.isfile(DECK):
        fail(f"the LAMMPS deck {DECK} is missing")
    make_dir(a.out)
    rows = measure(a, bench, lmp, mpirun, mpi_env())
    write_csv(os.path.join(a.out, "runs.csv"), ["code", "mode", "repeat", "us_per_particle_step",
                                                "particles"], rows)
    text, csv_rows = report(a, summarise(rows))
    write_csv(os.path.join(a.out, "peers.csv"),
              ["code", "mode", "particles", "steps", "repeats", "ranks", "min_us", "median_us",
               "lammps_over_ddem_min", "lammps_over_ddem_median"], csv_rows)
    with open(os.path.join(a.out, "peers.md"), "w") as f:
        f.write(text)
    say(text)
    if a.cases:
        records = measure_cases(a, bench, mpirun, mpi_env())
        with open(os.path.join(a.out, "case_runs.jsonl"), "w") as f:
            for r in records:
                f.write(json.dumps(r, sort_keys=True) + "\n")
        text, rows = report_cases(a, records)
        write_csv(os.path.join(a.out, "cases.csv"),
                  ["case", "mode", "ranks", "particles", "pairs_per_particle", "min_us",
                   "median_us", "pair_step_ns", *[f"{ph}_us" for ph in PHASES],
                   "bytes_per_particle"], rows)
        with open(os.path.join(a.out, "cases.md"), "w") as f:
            f.write(text)
        say(text)
    return 0


if __name__ == "__main__":
    main_guard(main)
