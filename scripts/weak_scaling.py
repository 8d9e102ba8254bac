#!/usr/bin/python3
"""Weak-scaling study of ddem: a fixed number of particles per rank at several rank counts.

  weak_scaling.py [--per-rank 250000] [--ranks 1,2,4,8] [--steps 20] [--repeats 1]
                  [--out weak-scaling-out] [--force] [--quick] [options]

For every rank count P it runs the bonded simple-cubic lattice of
examples/scaling/lattice_216k.yaml resized to n x n x n particles, n = round((per_rank x P)^(1/3)),
for --steps steps:

  mpirun -n P ddem run lattice_216k.yaml --quiet --set specimen.lattice.counts=[n,n,n]
         --set time.end=<steps x dt> --set output.directory=DIR/np<P>_r<k>

(oversubscribed when P exceeds the physical cores; `--launcher srun` inside a SLURM allocation).
The time step is that of the scenario (dt: auto), read once from a 64-particle probe run. Each
run's timings.csv gives the set-up time and the peak resident set size per rank (minimum and
maximum over ranks), which ddem measures since issue 12 ("scale out"): under ideal weak scaling
both stay constant as P grows, and so does the wall time per step.

DIR/weak_scaling.csv has one row per rank count, written after each P:
  ranks, per_rank, lattice_n, particles, steps, repeats
  setup_seconds           construction of the Simulation (slowest rank), minimum over repeats
  peak_rss_mb_min         peak RSS per rank (MiB), minimum over ranks (and repeats)
  peak_rss_mb_max         peak RSS per rank (MiB), maximum over ranks (and repeats)
  rss_max_ratio           peak_rss_mb_max / that of the smallest P of the table (P = 1 by
                          default; constant 1 under ideal weak scaling)
  setup_ratio             setup_seconds / that of the smallest P
  loop_seconds            time loop wall seconds, minimum over repeats
  output_seconds          its output phase (series rows, the snapshot at the last step)
  step_seconds            loop_seconds / steps
  core_us_per_particle_step   loop_seconds x P / (particles x steps) x 1e6: the summary's "us per
                          particle-step (all ranks)"; constant under ideal weak scaling
  efficiency              core_us_per_particle_step of the smallest P / that of this P

The study is resumable: a rank count whose row is in weak_scaling.csv is not run again unless
--force (the file must be of the same --per-rank and --steps; --force starts it again). Before
each launch the memory the run needs is estimated from the bytes per particle measured at the
smallest P (per-rank peak RSS growing with the total particle count as between the last two
rank counts measured; in proportion to it until two are): a size that does not fit in the
available memory (MemAvailable, or --max-memory-mb) is refused with a message instead of
swapping the machine.

Exit status: 0 done; 2 bad arguments, a failed run or a size refused for memory.
"""
import argparse
import math
import os
import re
import shlex
import sys

import ddem
from ddem import fail, main_guard, make_dir, note, say
from ddem.runner import (Launcher, find_program, mpi_env, physical_cores,
                         output_tail, run_checked, time_step_of)
from ddem.tables import TIMING_RESOURCES, read_csv_rows

PROG = os.path.basename(sys.argv[0])
REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCENARIO = os.path.join(REPO, "examples", "scaling", "lattice_216k.yaml")
CSV_NAME = "weak_scaling.csv"
COLUMNS = ["ranks", "per_rank", "lattice_n", "particles", "steps", "repeats", "setup_seconds",
           "peak_rss_mb_min", "peak_rss_mb_max", "rss_max_ratio", "setup_ratio", "loop_seconds",
           "output_seconds", "step_seconds", "core_us_per_particle_step", "efficiency"]
INTEGERS = ["ranks", "per_rank", "lattice_n", "particles", "steps", "repeats"]
OWN_KEYS = ("output.directory", "specimen.lattice.counts", "time.end")
QUICK_PER_RANK, QUICK_RANKS = 20000, "1,2"
MEMORY_MARGIN = 1.1  # the estimate must fit with 10% to spare


# ---------------------------------------------------------------------------------------------
# Arguments


def parse_ranks(text):
    return ddem.common.parse_ranks(text, "1,2,4,8")


def check_args(args):
    if args.quick:
        args.per_rank = QUICK_PER_RANK if args.per_rank is None else args.per_rank
        args.ranks = QUICK_RANKS if args.ranks is None else args.ranks
    args.per_rank = 250000 if args.per_rank is None else args.per_rank
    args.ranks = parse_ranks("1,2,4,8" if args.ranks is None else args.ranks)
    if args.per_rank < 100:
        fail(f"--per-rank {args.per_rank}: give at least 100 particles per rank")
    if args.steps < 1:
        fail(f"--steps {args.steps}: give at least 1 step")
    if args.repeats < 1:
        fail(f"--repeats {args.repeats}: give at least 1")
    if args.ranks_per_node is not None and args.ranks_per_node < 1:
        fail(f"--ranks-per-node {args.ranks_per_node}: give at least 1")
    if args.max_memory_mb is not None and args.max_memory_mb <= 0:
        fail(f"--max-memory-mb {args.max_memory_mb}: give a positive number of MiB")
    for s in args.set:
        if "=" not in s:
            fail(f"--set '{s}': expected key=value")
        if s.split("=", 1)[0].strip() in OWN_KEYS:
            fail(f"--set {s.split('=', 1)[0].strip()} is chosen by this script "
                 "(--out, --per-rank, --steps)")
    if not os.path.isfile(args.scenario):
        fail(f"scenario '{args.scenario}' does not exist")
    if args.ddem is None:
        args.ddem = "build/ddem" if os.path.exists("build/ddem") else \
            os.path.join(REPO, "build", "ddem")
    args.ddem = find_program(args.ddem, "ddem program", "--ddem")
    args.mpirun = find_program(args.mpirun or args.launcher, "MPI launcher", "--mpirun")
    try:
        args.extra = shlex.split(args.extra_launcher_args)
    except ValueError as e:
        fail(f"--extra-launcher-args: {e}")


def lattice_side(per_rank, ranks):
    """n of the n x n x n lattice closest to per_rank x ranks particles."""
    return max(2, round((per_rank * ranks) ** (1.0 / 3.0)))


# ---------------------------------------------------------------------------------------------
# Launching


class Study:
    """What every launch of one study shares: programs, launcher, scenario and overrides."""

    def __init__(self, args):
        self.args = args
        self.out = make_dir(os.path.abspath(args.out))
        self.launcher = Launcher(args.ddem, args.mpirun)
        self.env = mpi_env()

    def command(self, ranks, ddem_args):
        a = self.args
        if a.launcher == "srun":
            per_node = a.ranks_per_node or ranks
            prefix = [a.mpirun, f"--ntasks={ranks}", f"--nodes={math.ceil(ranks / per_node)}",
                      "--cpu-bind=cores", "--kill-on-bad-exit=1"]
            return prefix + a.extra + [a.ddem] + ddem_args
        self.launcher.ranks = ranks
        self.launcher.oversubscribe = ranks > physical_cores()
        cmd = self.launcher.command(ddem_args)
        k = cmd.index(a.ddem)
        return cmd[:k] + a.extra + cmd[k:]

    def ddem_args(self, run_dir, n, end, quiet=True):
        out = ["run", self.args.scenario, "--overwrite"] + (["--quiet"] if quiet else [])
        out += ["--set", f"specimen.lattice.counts=[{n},{n},{n}]", "--set", f"time.end={end!r}",
                "--set", f"output.directory={run_dir}"]
        for s in self.args.set:
            out += ["--set", s]
        return out

    def launch(self, cmd, what):
        return run_checked(cmd, self.env, what, self.args.verbose)

    def time_step(self):
        """The scenario's time step (s), from one step of a 4 x 4 x 4 lattice on one rank."""
        probe = os.path.join(self.out, "dt_probe")
        cmd = self.command(1, self.ddem_args(probe, 4, 1e-12, quiet=False))
        proc, _ = self.launch(cmd, "the time-step probe run")
        dt = time_step_of(proc.stdout)
        if dt is None or not dt > 0:
            fail(f"the time-step probe run printed no time step:\n{output_tail(proc.stdout, 15)}")
        return dt

    def run_once(self, ranks, n, end, k):
        """One run at `ranks` ranks: its timings.csv (dict), checked."""
        run_dir = os.path.join(self.out, f"np{ranks}_r{k}")
        timings = os.path.join(run_dir, "timings.csv")
        if os.path.exists(timings):
            os.remove(timings)  # a failed run must not leave an old result behind
        cmd = self.command(ranks, self.ddem_args(run_dir, n, end))
        self.launch(cmd, f"the run on {ranks} rank{'s' if ranks > 1 else ''}")
        run = ddem.Run(run_dir)
        t = run.timings
        if t is None:
            fail(f"'{timings}' was not written")
        if t["ranks"] != ranks:
            fail(f"'{timings}' reports {t['ranks']} ranks, expected {ranks}: is --mpirun the MPI "
                 "that ddem was built with?")
        missing = [c for c in TIMING_RESOURCES if c not in t]
        if missing:
            fail(f"'{timings}' has no column {', '.join(missing)}: this ddem predates the set-up "
                 "and memory measurement (rebuild it)")
        if t["steps"] < 1 or t["particles"] != n ** 3:
            fail(f"'{timings}': {t['steps']} steps of {t['particles']} particles, expected "
                 f"{n ** 3} particles")
        summary = run.summary
        if summary is None or summary.setup_seconds is None:
            fail(f"'{run.path('summary.txt')}' has no set-up and peak RSS line")
        return t




# ---------------------------------------------------------------------------------------------
# Results: weak_scaling.csv


def read_results(path, per_rank, steps, force):
    """{ranks: row} of an existing weak_scaling.csv of the same per_rank and steps ({} if none;
    with `force`, rows of another study are dropped instead of refused)."""
    if not os.path.exists(path) or len([r for r in read_csv_rows(path) if r]) < 2:
        return {}
    rows = ddem.read_records(path, COLUMNS, COLUMNS)
    for row in rows:
        for c in INTEGERS:
            row[c] = int(round(row[c]))
    other = [r for r in rows if (r["per_rank"], r["steps"]) != (per_rank, steps)]
    if other and not force:
        r = other[0]
        fail(f"'{path}' holds a study of {r['per_rank']} particles per rank and {r['steps']} "
             f"steps, not {per_rank} and {steps}: choose another --out, or --force to start "
             "this one there")
    return {r["ranks"]: r for r in rows if r not in other}


def derive(results):
    """Fills the ratio columns of every row against the smallest rank count of `results`."""
    if not results:
        return
    base = results[min(results)]
    for row in results.values():
        row["rss_max_ratio"] = row["peak_rss_mb_max"] / base["peak_rss_mb_max"]
        row["setup_ratio"] = (row["setup_seconds"] / base["setup_seconds"]
                              if base["setup_seconds"] > 0 else float("nan"))
        row["efficiency"] = (base["core_us_per_particle_step"] / row["core_us_per_particle_step"]
                             if row["core_us_per_particle_step"] > 0 else float("nan"))


def write_results(path, results):
    derive(results)
    ddem.write_csv(path, COLUMNS,
                   [[str(row[c]) if c in INTEGERS else f"{row[c]:.6g}" for c in COLUMNS]
                    for _, row in sorted(results.items())])


def aggregate(ranks, per_rank, n, reps):
    """The result row of one rank count from its repeats' timings: times are the minimum over
    the repeats, memory the extreme."""
    best = min(reps, key=lambda t: t["loop_seconds"])
    particles, steps = best["particles"], best["steps"]
    return {"ranks": ranks, "per_rank": per_rank, "lattice_n": n, "particles": particles,
            "steps": steps, "repeats": len(reps),
            "setup_seconds": min(t["setup_seconds"] for t in reps),
            "peak_rss_mb_min": min(t["peak_rss_mb_min"] for t in reps),
            "peak_rss_mb_max": max(t["peak_rss_mb_max"] for t in reps),
            "loop_seconds": best["loop_seconds"], "output_seconds": best["output"],
            "step_seconds": best["loop_seconds"] / steps,
            "core_us_per_particle_step": best["loop_seconds"] * ranks / (particles * steps) * 1e6}


def format_table(results, per_rank, steps):
    cols = [("ranks", "P", "{:d}"), ("lattice_n", "n", "{:d}"), ("particles", "particles", "{:d}"),
            ("setup_seconds", "set-up s", "{:.3g}"), ("setup_ratio", "x P1", "{:.2f}"),
            ("peak_rss_mb_min", "RSS min MB", "{:.1f}"),
            ("peak_rss_mb_max", "RSS max MB", "{:.1f}"), ("rss_max_ratio", "x P1", "{:.2f}"),
            ("step_seconds", "s/step", "{:.4g}"),
            ("core_us_per_particle_step", "core us/p-step", "{:.4g}"),
            ("efficiency", "efficiency", "{:.3f}")]
    cells = [[head for _, head, _ in cols]]
    for _, row in sorted(results.items()):
        cells.append([f.format(row[key]) for key, _, f in cols])
    widths = [max(len(r[i]) for r in cells) for i in range(len(cols))]
    lines = ["  ".join(c.rjust(w) for c, w in zip(r, widths)) for r in cells]
    base = min(results)
    title = (f"weak scaling: {per_rank} particles per rank, {steps} steps; peak RSS per rank "
             f"(MiB) over ranks; ratios and efficiency against P = {base}")
    return "\n".join([title] + lines)


# ---------------------------------------------------------------------------------------------
# Memory check


def available_mb():
    """MemAvailable of this machine (MiB), or None where /proc/meminfo does not say."""
    try:
        with open("/proc/meminfo") as f:
            m = re.search(r"^MemAvailable:\s+(\d+) kB", f.read(), re.M)
    except OSError:
        return None
    return int(m.group(1)) / 1024.0 if m else None


def per_rank_estimate(results, particles):
    """(peak RSS per rank in MiB at `particles` in all, how) from the rows measured so far."""
    done = sorted(results.values(), key=lambda r: r["particles"])
    base = done[0]
    bpp = base["peak_rss_mb_max"] * 2 ** 20 / base["particles"]
    last, exponent = done[-1], 1.0
    if len(done) >= 2:
        prev = done[-2]
        if last["particles"] > 1.2 * prev["particles"]:
            exponent = max(0.0, math.log(last["peak_rss_mb_max"] / prev["peak_rss_mb_max"])
                           / math.log(last["particles"] / prev["particles"]))
    estimate = last["peak_rss_mb_max"] * (particles / last["particles"]) ** exponent
    how = (f"{bpp:.0f} bytes per particle at P = {base['ranks']}, per-rank peak growing as "
           f"(particles)^{exponent:.2f}")
    return estimate, how


def check_memory(args, results, ranks, particles):
    """Failure if the run at `ranks` ranks is not expected to fit in memory."""
    if args.no_memory_check or not results:
        return
    limit = args.max_memory_mb if args.max_memory_mb is not None else available_mb()
    if limit is None:
        note("warning: no memory check (no MemAvailable in /proc/meminfo; see --max-memory-mb)")
        return
    per_rank, how = per_rank_estimate(results, particles)
    on_node = min(ranks, args.ranks_per_node or ranks)
    need = per_rank * on_node * MEMORY_MARGIN
    if need > limit:
        source = "--max-memory-mb" if args.max_memory_mb is not None else "MemAvailable"
        fail(f"P = {ranks} ({particles} particles) would need an estimated {need / 1024:.2f} GiB "
             f"on this node ({on_node} rank{'s' if on_node > 1 else ''} x {per_rank:.0f} MiB, "
             f"+{100 * (MEMORY_MARGIN - 1):.0f}%; {how}), but only {limit / 1024:.2f} GiB is "
             f"available ({source}); not started, to avoid swapping. Lower --per-rank or "
             "--ranks, spread the ranks over nodes (--ranks-per-node), or skip the check "
             "with --no-memory-check")


# ---------------------------------------------------------------------------------------------


def run_study(args):
    study = Study(args)
    path = os.path.join(study.out, CSV_NAME)
    results = read_results(path, args.per_rank, args.steps, args.force)
    if args.force:
        results = {p: r for p, r in results.items() if p not in args.ranks}
    todo = [p for p in args.ranks if p not in results]
    for p in args.ranks:
        if p in results:
            say(f"P = {p}: (skipped: result row exists in {path})")
    if todo:
        dt = study.time_step()
        # Half a step short of `steps` steps, so that the rounding of the printed dt (4
        # significant digits) cannot add a step.
        end = float(f"{(args.steps - 0.5) * dt:.6g}")
        note(f"time step {dt:.4g} s: time.end = {end:.6g} s for {args.steps} steps")
    try:
        for p in todo:
            n = lattice_side(args.per_rank, p)
            check_memory(args, results, p, n ** 3)
            reps = []
            for k in range(1, args.repeats + 1):
                over = args.launcher == "mpirun" and p > physical_cores()
                note(f"P = {p}: {n}^3 = {n ** 3} particles, repeat {k}/{args.repeats}"
                     + (" (oversubscribed)" if over else ""))
                t = study.run_once(p, n, end, k)
                note(f"  set-up {t['setup_seconds']:.2f} s, peak RSS per rank "
                     f"{t['peak_rss_mb_min']:.0f}..{t['peak_rss_mb_max']:.0f} MiB, loop "
                     f"{t['loop_seconds']:.2f} s for {t['steps']} steps")
                if t["steps"] != args.steps:
                    note(f"  warning: {t['steps']} steps run, not {args.steps}")
                reps.append(t)
            results[p] = aggregate(p, args.per_rank, n, reps)
            write_results(path, results)
    finally:
        if results:
            derive(results)
            say(format_table(results, args.per_rank, args.steps))
            say(f"results in {path}")


def main():
    p = argparse.ArgumentParser(
        prog=PROG,
        description="Weak-scaling study of ddem: a bonded simple-cubic lattice of about "
                    "PER_RANK x P particles on P ranks, for each P of --ranks; records set-up "
                    "time, peak RSS per rank and time per particle-step in DIR/weak_scaling.csv.",
        epilog="Rows already in weak_scaling.csv are kept (resumable) unless --force.")
    p.add_argument("--ranks", help="comma-separated rank counts (default 1,2,4,8)")
    p.add_argument("--per-rank", type=int, help="particles per rank (default 250000)")
    p.add_argument("--steps", type=int, default=20, help="time steps per run (default 20)")
    p.add_argument("--repeats", type=int, default=1,
                   help="runs per rank count (default 1); times are the minimum over them")
    p.add_argument("--out", default="weak-scaling-out", metavar="DIR",
                   help="output directory (default weak-scaling-out)")
    p.add_argument("--force", action="store_true",
                   help="run the rank counts again even where weak_scaling.csv has their row")
    p.add_argument("--quick", action="store_true",
                   help=f"smoke test: --per-rank {QUICK_PER_RANK} --ranks {QUICK_RANKS} "
                        "(unless given)")
    p.add_argument("--scenario", default=SCENARIO,
                   help="lattice scenario (default examples/scaling/lattice_216k.yaml)")
    p.add_argument("--ddem", help="ddem program (default build/ddem, in the current directory "
                                  "or the repository)")
    p.add_argument("--launcher", choices=["mpirun", "srun"], default="mpirun",
                   help="mpirun -n P --bind-to none [--oversubscribe] (default), or srun "
                        "--ntasks=P --nodes=ceil(P/RANKS_PER_NODE) inside a SLURM allocation")
    p.add_argument("--mpirun", help="the launcher program (default: mpirun or srun)")
    p.add_argument("--extra-launcher-args", default="", metavar="ARGS",
                   help="extra launcher arguments, one shell-quoted string (write it with '=' "
                        "when it starts with a dash)")
    p.add_argument("--ranks-per-node", type=int,
                   help="ranks placed on one node (default: all on this machine); sets srun's "
                        "node count and how many ranks the memory check puts on one node")
    p.add_argument("--max-memory-mb", type=float,
                   help="memory a run may use on one node, MiB (default: MemAvailable now)")
    p.add_argument("--no-memory-check", action="store_true",
                   help="launch every size, even one estimated not to fit in memory")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="further scenario override passed to ddem (repeatable)")
    p.add_argument("-v", "--verbose", action="store_true", help="print each command")
    args = p.parse_args()
    check_args(args)
    run_study(args)


if __name__ == "__main__":
    main_guard(main)
