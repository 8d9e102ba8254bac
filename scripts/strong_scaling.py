#!/usr/bin/python3
"""Strong-scaling study of ddem: one scenario at several rank counts, repeated.

Three modes:

  strong_scaling.py SCENARIO --ranks 1,2,4 --repeats 3 --out DIR [options]
      Runs `mpirun -n N ddem run SCENARIO --quiet --set output.directory=DIR/np<N>_r<k>` for
      every rank count N and repeat k (repeats outermost, so a drift of the machine spreads over
      all rank counts), reads each run's timings.csv and writes DIR/scaling.csv and
      DIR/scaling.png.
  strong_scaling.py --collect DIR
      Runs nothing: builds DIR/scaling.csv and DIR/scaling.png from the run directories
      DIR/np<N>_r<k>/timings.csv that already exist (written by jobs/strong_scaling.slurm or .pbs,
      or by an earlier study).
  strong_scaling.py --from-csv DIR/scaling.csv
      Only re-plots (and prints) an existing scaling.csv.

scaling.csv has one row per rank count:
  ranks, particles, steps, repeats
  loop_seconds          time loop wall seconds, minimum over the repeats
  loop_seconds_median   median over the repeats
  integrate ... output  per-phase seconds (maximum over ranks, as ddem writes them) of the repeat
                        with the minimum loop time
  us_per_particle_step  loop_seconds / (particles x steps), in microseconds (wall time)
  core_us_per_particle_step   the same times the rank count (cost; constant under ideal scaling;
                        the figure ddem's summary prints as "us per particle-step (all ranks)")
  speedup               T(n_min) / T(n) x n_min, with n_min the smallest rank count measured
                        (so it is the speedup over one rank if n_min = 1, and assumes ideal
                        scaling up to n_min otherwise)
  efficiency            speedup / n
"""
import argparse
import os
import re
import shlex
import statistics
import sys

import ddem
from ddem import Failure, fail, main_guard, make_dir, note, read_table, read_timings
from ddem.runner import (find_program, mpi_env, mpirun_prefix, physical_cores,
                         run_checked)
from ddem.tables import OPTIONAL_PHASES
from ddem.tables import TIMING_PHASES as PHASES

PROG = os.path.basename(sys.argv[0])

SCALING_COLUMNS = (["ranks", "particles", "steps", "repeats", "loop_seconds", "loop_seconds_median"]
                   + PHASES
                   + ["us_per_particle_step", "core_us_per_particle_step", "speedup", "efficiency"])
RUN_DIR_RE = re.compile(r"^np(\d+)_r(\d+)$")


# ---------------------------------------------------------------------------------------------
# Reading and writing CSV files


def read_run_timings(path):
    """A run's timings.csv (ddem.read_timings), with at least one rank, particle and step."""
    t = read_timings(path)
    if t["ranks"] < 1 or t["particles"] < 1 or t["steps"] < 1:
        fail(f"'{path}': ranks, particles and steps must be at least 1")
    return t


def read_scaling(path):
    """Rows of a scaling.csv (as written by this script), as dicts of numbers."""
    if os.path.isdir(path):
        fail(f"'{path}' is a directory; give the scaling.csv file")
    required = [c for c in SCALING_COLUMNS if c not in OPTIONAL_PHASES]
    table = read_table(path, required, "scaling.csv")
    if len(table) == 0:
        fail(f"'{path}' has no data rows")
    rows = [{c: row.get(c, 0.0) for c in SCALING_COLUMNS} for row in table.rows()]
    for row in rows:
        for name in ("ranks", "particles", "steps", "repeats"):
            row[name] = int(round(row[name]))
    rows.sort(key=lambda row: row["ranks"])
    return rows


def write_scaling(path, table):
    ddem.write_csv(path, SCALING_COLUMNS,
              [[row[c] if isinstance(row[c], int) else f"{row[c]:.6g}" for c in SCALING_COLUMNS]
               for row in table])


# ---------------------------------------------------------------------------------------------
# Aggregation


def aggregate(runs):
    """runs: {ranks: [timings dict, ...]} -> scaling table (list of dicts, by rank count)."""
    if not runs:
        fail("no timings to aggregate")
    table = []
    for n in sorted(runs):
        reps = runs[n]
        best = min(reps, key=lambda t: t["loop_seconds"])
        loops = [t["loop_seconds"] for t in reps]
        row = {"ranks": n, "particles": best["particles"], "steps": best["steps"],
               "repeats": len(reps), "loop_seconds": best["loop_seconds"],
               "loop_seconds_median": statistics.median(loops)}
        for p in PHASES:
            row[p] = best[p]
        per = best["loop_seconds"] / (best["particles"] * best["steps"]) * 1e6
        row["us_per_particle_step"] = per
        row["core_us_per_particle_step"] = per * n
        table.append(row)
    particles = {row["particles"] for row in table}
    steps = {row["steps"] for row in table}
    if len(particles) > 1 or len(steps) > 1:
        note("warning: the runs differ in particle count or step count "
             f"(particles {sorted(particles)}, steps {sorted(steps)}): the speedup compares "
             "wall time per particle-step")
    n0 = table[0]
    for row in table:
        # Time per particle-step, so that runs of different lengths still compare.
        t0 = n0["us_per_particle_step"]
        t = row["us_per_particle_step"]
        row["speedup"] = (t0 / t) * n0["ranks"] if t > 0 else float("nan")
        row["efficiency"] = row["speedup"] / row["ranks"]
    return table


def collect(directory):
    """{ranks: [timings]} from DIR/np<N>_r<k>/timings.csv."""
    if not os.path.isdir(directory):
        fail(f"'{directory}' is not a directory")
    runs = {}
    found = 0
    for name in sorted(os.listdir(directory)):
        m = RUN_DIR_RE.match(name)
        if not m or not os.path.isdir(os.path.join(directory, name)):
            continue
        found += 1
        path = os.path.join(directory, name, "timings.csv")
        if not os.path.isfile(path):
            note(f"warning: skipping '{os.path.join(directory, name)}': no timings.csv "
                 "(the run failed or is unfinished)")
            continue
        t = read_run_timings(path)
        n = int(m.group(1))
        if t["ranks"] != n:
            fail(f"'{path}' reports {t['ranks']} ranks but its directory says {n}")
        runs.setdefault(n, []).append(t)
    if not runs:
        if found:
            fail(f"no run directory in '{directory}' has a timings.csv")
        fail(f"no run directories np<N>_r<k> in '{directory}'")
    return runs


# ---------------------------------------------------------------------------------------------
# Output: table and plot


def format_table(table):
    cols = [("ranks", "ranks", "{:d}"), ("repeats", "reps", "{:d}"),
            ("loop_seconds", "loop min s", "{:.4g}"), ("loop_seconds_median", "median s", "{:.4g}"),
            ("us_per_particle_step", "us/p-step", "{:.4g}"),
            ("core_us_per_particle_step", "core us/p-step", "{:.4g}"),
            ("speedup", "speedup", "{:.3f}"), ("efficiency", "efficiency", "{:.3f}")]
    cols += [(p, p, "{:.3g}") for p in PHASES]
    cells = [[head for _, head, _ in cols]]
    for row in table:
        cells.append([fmt.format(row[key]) for key, _, fmt in cols])
    widths = [max(len(r[i]) for r in cells) for i in range(len(cols))]
    lines = ["  ".join(c.rjust(w) for c, w in zip(r, widths)) for r in cells]
    first = table[0]
    title = (f"strong scaling: {first['particles']} particles, {first['steps']} steps; "
             "phase seconds are maxima over ranks, from the fastest repeat")
    return "\n".join([title] + lines)


def plot(table, path, title):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as e:
        fail(f"matplotlib is needed for the plot ({e}); install python3-matplotlib, or run "
             "with /usr/bin/python3")
    ranks = [row["ranks"] for row in table]
    speedup = [row["speedup"] for row in table]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(13, 4.8))

    ax1.plot(ranks, ranks, "k--", lw=1, label="ideal")
    ax1.plot(ranks, speedup, "o-", color="tab:blue", label="measured")
    for n, s, row in zip(ranks, speedup, table):
        ax1.annotate(f"{100 * row['efficiency']:.0f}%", (n, s), textcoords="offset points",
                     xytext=(4, -12), fontsize=8)
    if len(ranks) > 1 and ranks[-1] / ranks[0] >= 8:
        ax1.set_xscale("log", base=2)
        ax1.set_yscale("log", base=2)
    ax1.set_xticks(ranks)
    ax1.set_xticklabels([str(n) for n in ranks])
    ax1.set_xlabel("MPI ranks")
    ax1.set_ylabel(f"speedup (T(n_min)/T(n) x n_min, n_min = {ranks[0]})")
    ax1.set_title("speedup (labels: parallel efficiency)")
    ax1.grid(True, which="both", alpha=0.3)
    ax1.legend()

    # Phases below 1% of the loop in every run are merged so that the legend stays readable.
    share = {p: max(row[p] / row["loop_seconds"] if row["loop_seconds"] > 0 else 0
                    for row in table) for p in PHASES}
    shown = [p for p in PHASES if share[p] >= 0.01]
    small = [p for p in PHASES if p not in shown]
    x = list(range(len(table)))
    bottom = [0.0] * len(table)
    colours = plt.get_cmap("tab10")
    for i, p in enumerate(shown):
        vals = [row[p] for row in table]
        ax2.bar(x, vals, bottom=bottom, color=colours(i % 10), label=p, width=0.6)
        bottom = [b + v for b, v in zip(bottom, vals)]
    if small:
        vals = [sum(row[p] for p in small) for row in table]
        ax2.bar(x, vals, bottom=bottom, color="lightgrey", width=0.6,
                label="other (" + ", ".join(small) + ")")
    ax2.plot(x, [row["loop_seconds"] for row in table], "k_", ms=30, mew=2,
             label="time loop (wall)")
    ax2.set_xticks(x)
    ax2.set_xticklabels([str(n) for n in ranks])
    ax2.set_xlabel("MPI ranks")
    ax2.set_ylabel("seconds (each phase: maximum over ranks)")
    ax2.set_title("time per phase, fastest repeat")
    ax2.grid(True, axis="y", alpha=0.3)
    handles, labels = ax2.get_legend_handles_labels()
    ax2.legend(handles[::-1], labels[::-1], fontsize=8, loc="upper left",
               bbox_to_anchor=(1.02, 1.0), borderaxespad=0)

    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    try:
        fig.savefig(path, dpi=120)
    except OSError as e:
        fail(f"cannot write '{path}': {e.strerror}")
    plt.close(fig)


def finish(table, out_dir, title, write_csv=True):
    make_dir(out_dir)
    csv_path = os.path.join(out_dir, "scaling.csv")
    png_path = os.path.join(out_dir, "scaling.png")
    if write_csv:
        write_scaling(csv_path, table)
    print(format_table(table))
    print(f"wrote {csv_path}" if write_csv else f"read {csv_path}")
    try:
        plot(table, png_path, title)
    except Failure as e:
        if not write_csv:
            raise  # --from-csv: the plot is the point
        note(f"warning: no plot: {e}")  # the table is written; re-plot later with --from-csv
        return
    print(f"wrote {png_path}")


# ---------------------------------------------------------------------------------------------
# Running


def parse_ranks(text):
    return ddem.common.parse_ranks(text, "1,2,4")




def run_study(args):
    ranks = parse_ranks(args.ranks)
    if args.repeats < 1:
        fail("--repeats must be at least 1")
    scenario = args.scenario
    if not os.path.isfile(scenario):
        fail(f"scenario '{scenario}' does not exist")
    for s in args.set:
        key = s.split("=", 1)[0].strip()
        if "=" not in s:
            fail(f"--set '{s}': expected key=value")
        if key == "output.directory":
            fail("--set output.directory is chosen by this script (DIR/np<N>_r<k>); use --out")
    ddem_path = find_program(args.ddem, "ddem program", "--ddem")
    mpirun = find_program(args.mpirun, "MPI launcher", "--mpirun")
    try:
        extra = shlex.split(args.extra_mpirun_args)
    except ValueError as e:
        fail(f"--extra-mpirun-args: {e}")
    cores = args.cores if args.cores else physical_cores()
    out_dir = os.path.abspath(args.out)
    make_dir(out_dir)

    env = mpi_env()

    runs = {}
    total = len(ranks) * args.repeats
    done = 0
    for k in range(1, args.repeats + 1):
        for n in ranks:
            run_dir = os.path.join(out_dir, f"np{n}_r{k}")
            timings = os.path.join(run_dir, "timings.csv")
            if os.path.exists(timings):
                os.remove(timings)  # a failed run must not leave an old result behind
            over = n > cores
            # Open MPI refuses to bind more ranks than cores, so oversubscribed runs float.
            cmd = mpirun_prefix(mpirun, n, "core" if args.bind == "core" and not over else "none",
                                oversubscribe=over, extra=extra)
            cmd += [ddem_path, "run", scenario, "--quiet", "--overwrite", "--set",
                    f"output.directory={run_dir}"]
            for s in args.set:
                cmd += ["--set", s]
            done += 1
            note(f"[{done}/{total}] {n} rank{'s' if n > 1 else ''}, repeat {k}"
                 + (f" (oversubscribed: {cores} cores, not bound)" if over else ""))
            run_checked(cmd, env, "run", args.verbose)
            t = read_run_timings(timings)
            if t["ranks"] != n:
                fail(f"'{timings}' reports {t['ranks']} ranks, expected {n}: is --mpirun the MPI "
                     "that ddem was built with?")
            note(f"  loop {t['loop_seconds']:.3f} s, {t['steps']} steps, "
                 f"{t['particles']} particles")
            runs.setdefault(n, []).append(t)
    table = aggregate(runs)
    finish(table, out_dir, f"{os.path.basename(scenario)} on {platform_name()}, "
           f"bind {args.bind}, {args.repeats} repeat(s)")


def platform_name():
    import socket
    return f"{socket.gethostname()} ({physical_cores()} cores)"


# ---------------------------------------------------------------------------------------------


def main():
    p = argparse.ArgumentParser(
        prog=PROG,
        description="Strong-scaling study of ddem: runs a scenario at several rank counts and "
                    "writes scaling.csv and scaling.png. With --collect or --from-csv nothing is "
                    "run.",
        epilog="speedup = T(n_min)/T(n) x n_min and efficiency = speedup/n, with T the minimum "
               "time-loop wall time over the repeats and n_min the smallest rank count measured.")
    p.add_argument("scenario", nargs="?", help="scenario YAML file (run mode)")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--collect", metavar="DIR",
                      help="build DIR/scaling.csv and scaling.png from existing run directories "
                           "DIR/np<N>_r<k>/timings.csv; runs nothing")
    mode.add_argument("--from-csv", metavar="CSV",
                      help="re-plot an existing scaling.csv (writes scaling.png beside it)")
    p.add_argument("--ranks", default="1,2", help="comma-separated rank counts (default 1,2)")
    p.add_argument("--repeats", type=int, default=3, help="runs per rank count (default 3)")
    p.add_argument("--out", metavar="DIR",
                   help="output directory (run mode: required; --collect/--from-csv: where "
                        "scaling.csv/.png go, default beside the input)")
    p.add_argument("--ddem", default="build/ddem", help="ddem program (default build/ddem)")
    p.add_argument("--mpirun", default="mpirun", help="MPI launcher (default mpirun)")
    p.add_argument("--bind", choices=["core", "none"], default="core",
                   help="core: --bind-to core (default; oversubscribed runs are not bound); "
                        "none: --bind-to none")
    p.add_argument("--cores", type=int, default=0,
                   help="cores available (default: physical cores of this machine); runs with "
                        "more ranks get --oversubscribe")
    p.add_argument("--extra-mpirun-args", default="", metavar="ARGS",
                   help="extra launcher arguments, one shell-quoted string; write it with '=' "
                        "when it starts with a dash, e.g. --extra-mpirun-args='--mca btl ^openib'")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="scenario override passed to ddem (repeatable); output.directory is "
                        "set by this script")
    p.add_argument("-v", "--verbose", action="store_true", help="print each command")
    args = p.parse_args()

    if args.collect or args.from_csv:
        if args.scenario:
            p.error("a scenario is given only in run mode, not with --collect or --from-csv")
        if args.from_csv:
            table = read_scaling(args.from_csv)
            src_dir = os.path.dirname(os.path.abspath(args.from_csv))
            out_dir = args.out or src_dir
            write_csv = os.path.abspath(out_dir) != src_dir or \
                os.path.basename(args.from_csv) != "scaling.csv"
            finish(table, out_dir, f"from {args.from_csv}", write_csv=write_csv)
        else:
            table = aggregate(collect(args.collect))
            finish(table, args.out or args.collect, f"collected from {args.collect}")
    else:
        if not args.scenario:
            p.error("give a scenario (run mode), or --collect DIR, or --from-csv CSV")
        if not args.out:
            p.error("run mode needs --out DIR")
        run_study(args)


if __name__ == "__main__":
    main_guard(main)
