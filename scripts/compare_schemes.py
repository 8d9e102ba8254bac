#!/usr/bin/python3
"""Run one scenario with the lagged and with the converged DDEM scheme and compare them.

  compare_schemes.py SCENARIO.yaml --out DIR [--ranks N] [--set key=value ...] [--petsc '...']
  compare_schemes.py --replot DIR          (re-plot DIR/lagged and DIR/converged, runs nothing)

Runs, one after the other, with N ranks (default 1):
  mpirun -n N ddem run SCENARIO --quiet [--set ...] --set scheme=lagged    --set output.directory=DIR/lagged
  mpirun -n N ddem run SCENARIO --quiet [--set ...] --set scheme=converged --set output.directory=DIR/converged -- PETSC
(--petsc is split like a shell command line and goes after `--` of the converged run only).

Writes:
  DIR/compare.png   six panels, lagged solid, converged dashed:
                    load (applied_load; with walls: the compressive force on the moving walls,
                    -F.n) vs shortening; probe u_x vs time; kinetic and elastic energy vs time;
                    solver nonlinear/linear iterations and function evaluations per step (converged,
                    sampled at the series rows); wall time per step (wall_time and step differences
                    between series rows) vs time; and the lagged - converged difference of the
                    shortening and probe u_x, divided by the largest converged |value|, vs time
  DIR/compare_summary.txt   the summary table also printed on the terminal: final time, steps,
                    final shortening, probe u_x and load with their relative difference
                    (lagged - converged) / |converged|, total wall time, time per step, mean
                    solver iterations and function evaluations per step; for runs with a
                    `macro` section also E and nu (Bagi, `ddem analyze`), the peak plate
                    stress and its plate strain, the bonds broken at the peak and at the end
                    (macro.csv) and the tensile share of the failures (broken_bonds.h5)

An unstable run (exit status 3) is reported and plotted up to where it stopped; the relative
differences are then taken at the last time both runs reached.
"""
import argparse
import json
import math
import os
import shlex
import subprocess
import sys

import ddem
from ddem import Failure, fail, main_guard, make_dir, note
from ddem.runner import Launcher, find_program, first_error, launcher_lines

PROG = os.path.basename(sys.argv[0])
HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT_DDEM = os.path.join(os.path.dirname(HERE), "build", "ddem")
SCHEMES = ["lagged", "converged"]


# ---------------------------------------------------------------------------------------------
# Reading the runs


def optional(read):
    """read(), or None if it fails (an unfinished run's files may be missing or cut)."""
    try:
        return read()
    except Failure:
        return None


def series_columns(run_dir):
    """dict column -> list of floats, or None if series.csv is missing or has no rows."""
    series = run_dir.series
    if series is None or len(series) == 0:
        return None
    return {name: series[name].tolist() for name in series.names}


def walls_of(run_dir):
    """[(name, unit normal, moving)] of the resolved scenario (None without it or PyYAML)."""
    doc = optional(lambda: run_dir.scenario)
    if doc is None:
        return None
    walls = []
    for i, w in enumerate(doc.get("walls") or []):
        try:
            n = [float(c) for c in w["normal"]]
            v = [float(c) for c in (w.get("velocity") or [0, 0, 0])]
        except (KeyError, TypeError, ValueError):
            continue
        ln = math.sqrt(sum(c * c for c in n)) or 1.0
        walls.append((str(w.get("name", f"wall{i}")), [c / ln for c in n],
                      any(c != 0.0 for c in v)))
    return walls


class SchemeRun:
    """The output of one scheme's run (DIR/<scheme>), with what the summary and plot need."""

    def __init__(self, scheme, run_dir, exit_code=None, wall=None, message=""):
        self.scheme = scheme
        self.dir = run_dir
        self.exit_code = exit_code
        self.wall = wall
        self.message = message
        output = ddem.Run(run_dir)
        self.output = output
        self.series = series_columns(output)
        self.timings = optional(lambda: output.timings)
        self.walls = walls_of(output)
        if self.exit_code is None:  # --replot: infer
            if self.series is None:
                self.exit_code = -1
            else:
                self.exit_code = 0 if self.timings is not None else 3

    @property
    def ok(self):
        return self.series is not None

    @property
    def macro(self):
        """macro.csv (read once, by ddem.Run), or None for a run without a `macro` section."""
        return self.output.macro

    def col(self, name):
        if not self.ok or name not in self.series:
            return None
        return self.series[name]

    def final(self, name):
        c = self.col(name)
        return c[-1] if c else float("nan")

    def load(self):
        """(label, values): compressive force on the moving walls, else applied_load."""
        if not self.ok:
            return None, None
        walls = self.walls or []
        if walls:
            sel = [w for w in walls if w[2]] or walls
            total = None
            names = []
            for name, n, _ in sel:
                cx, cy, cz = (self.col(f"{name}_f{a}") for a in "xyz")
                if cx is None or cy is None or cz is None:
                    continue
                f = [-(a * n[0] + b * n[1] + c * n[2]) for a, b, c in zip(cx, cy, cz)]
                total = f if total is None else [p + q for p, q in zip(total, f)]
                names.append(name)
            if total is not None:
                return "force on " + " + ".join(names) + " (N, compressive)", total
        c = self.col("applied_load")
        return ("applied load (N)", c) if c is not None else (None, None)

    def per_step(self, name):
        """(times, value) at rows with step > 0."""
        t, s, v = self.col("time"), self.col("step"), self.col(name)
        if t is None or v is None:
            return [], []
        sel = [(ti, vi) for ti, si, vi in zip(t, s, v) if si > 0]
        return [a for a, _ in sel], [b for _, b in sel]

    def wall_per_step(self):
        """(times, seconds per step) from consecutive series rows."""
        t, s, w = self.col("time"), self.col("step"), self.col("wall_time")
        if t is None:
            return [], []
        ts, vs = [], []
        for k in range(1, len(t)):
            ds = s[k] - s[k - 1]
            if ds > 0 and s[k - 1] > 0:  # skip the first interval (setup and step 0 output)
                ts.append(t[k])
                vs.append((w[k] - w[k - 1]) / ds)
        return ts, vs

    def steps(self):
        if self.timings and "steps" in self.timings:
            return int(self.timings["steps"])
        return int(self.final("step")) if self.ok else 0

    def total_wall(self):
        """Wall seconds of the time loop (timings.csv), else of the last series row."""
        if self.timings and "loop_seconds" in self.timings:
            return self.timings["loop_seconds"]
        return self.final("wall_time")

    def seconds_per_step(self):
        """loop_seconds / steps (timings.csv); for a run that stopped early, the wall time
        between the first and the last series row after step 0, over the steps in between."""
        if self.timings and self.timings.get("steps", 0) > 0 and "loop_seconds" in self.timings:
            return self.timings["loop_seconds"] / self.timings["steps"]
        s, w = self.col("step"), self.col("wall_time")
        if not s:
            return float("nan")
        k = [i for i, x in enumerate(s) if x > 0]
        if len(k) < 2 or s[k[-1]] <= s[k[0]]:
            return float("nan")
        return (w[k[-1]] - w[k[0]]) / (s[k[-1]] - s[k[0]])

    def mean_of(self, name):
        _, v = self.per_step(name)
        v = [x for x in v if math.isfinite(x)]
        return sum(v) / len(v) if v else float("nan")

    def state(self):
        # Exit 3: the lagged scheme diverged, or the converged scheme's solve did not converge.
        stop = "UNSTABLE (exit 3)" if self.scheme == "lagged" else "SOLVE FAILED (exit 3)"
        return {0: "finished", 3: stop, -1: "no output"}.get(
            self.exit_code, f"failed (exit {self.exit_code})")


# ---------------------------------------------------------------------------------------------
# Running


def run_schemes(args):
    scenario = args.scenario
    if not os.path.isfile(scenario):
        fail(f"scenario '{scenario}' does not exist")
    scenario = os.path.abspath(scenario)
    for s in args.set:
        if "=" not in s:
            fail(f"--set '{s}': expected key=value")
        key = s.split("=", 1)[0].strip()
        if key in ("scheme", "output.directory"):
            fail(f"--set {key} is chosen by this script")
    try:
        petsc = shlex.split(args.petsc) if args.petsc else []
    except ValueError as e:
        fail(f"--petsc: {e}")
    if args.ranks < 1:
        fail("--ranks must be at least 1")
    ddem_path = find_program(args.ddem, "ddem program", "--ddem")
    mpirun = find_program(args.mpirun, "MPI launcher", "--mpirun")
    out_dir = os.path.abspath(args.out)
    make_dir(out_dir)
    launcher = Launcher(ddem_path, mpirun, args.ranks)

    runs = {}
    for scheme in SCHEMES:
        run_dir = os.path.join(out_dir, scheme)
        for f in ("series.csv", "timings.csv", "summary.txt"):
            try:
                os.remove(os.path.join(run_dir, f))  # no stale results from an earlier run
            except FileNotFoundError:
                pass
            except OSError as e:
                fail(f"cannot remove '{os.path.join(run_dir, f)}': {e.strerror}")
        ddem_args = ["run", scenario, "--quiet", "--overwrite"]  # DIR/<scheme> is this script's
        for s in ["output.snapshot_every=1000000000"] + args.set + [
                f"scheme={scheme}", f"output.directory={run_dir}"]:
            ddem_args += ["--set", s]
        if scheme == "converged" and petsc:
            ddem_args += ["--"] + petsc
        print(f"{scheme}: {shlex.join(launcher.command(ddem_args))}", flush=True)
        proc, wall, _ = launcher.run(ddem_args)
        lines = launcher_lines(proc.stderr)
        msg = first_error(proc.stderr) if lines else ""
        if proc.returncode == 2:
            fail(f"{scheme} run: ddem rejected the input: {msg}")
        run = SchemeRun(scheme, run_dir, proc.returncode, wall, msg)
        if proc.returncode == 0:
            print(f"  finished in {wall:.1f} s", flush=True)
        elif proc.returncode == 3:
            what = ("went UNSTABLE" if scheme == "lagged"
                    else "stopped: its nonlinear solve did not converge")
            print(f"  the {scheme} run {what} (exit 3) after {wall:.1f} s; plotting what it wrote",
                  flush=True)
        else:
            print(f"  the {scheme} run failed (exit {proc.returncode}): {msg}", flush=True)
        for l in lines:
            if "warning" in l:
                note(f"{scheme}: {l.strip()}")
        runs[scheme] = run
    report(runs, out_dir, os.path.basename(scenario), args.petsc, args.ddem)


def replot(args):
    out_dir = os.path.abspath(args.replot)
    if not os.path.isdir(out_dir):
        fail(f"'{args.replot}' is not a directory")
    runs = {s: SchemeRun(s, os.path.join(out_dir, s)) for s in SCHEMES}
    if not any(r.ok for r in runs.values()):
        fail(f"no series.csv in '{out_dir}/lagged' or '{out_dir}/converged'")
    report(runs, out_dir, os.path.basename(out_dir), "", args.ddem)


# ---------------------------------------------------------------------------------------------
# Summary and plot


def rel(a, b):
    if not (math.isfinite(a) and math.isfinite(b)):
        return float("nan")
    if b == 0:
        return 0.0 if a == 0 else float("inf")
    return (a - b) / abs(b)


def at_time(run, name, t):
    """Value of a column at the last row with time <= t (series rows of both runs coincide)."""
    tc, v = run.col("time"), run.col(name)
    if tc is None or v is None:
        return float("nan")
    k = max((i for i, ti in enumerate(tc) if ti <= t * (1 + 1e-12)), default=None)
    return v[k] if k is not None else float("nan")


def macro_of(run, ddem_program):
    """Compression results of a run with a `macro` section, None without macro.csv: E and nu
    (Bagi, over the linear range) from `ddem analyze --json`; the peak plate stress, its plate
    strain and the bonds broken then and at the end from macro.csv; the share of tensile
    failures from broken_bonds.h5. Values it cannot get are NaN."""
    rows = run.macro
    if rows is None:
        return None
    nan = float("nan")
    out = {"E": nan, "nu": nan, "peak_stress": nan, "peak_strain": nan, "peak_time": nan,
           "broken_at_peak": nan, "broken_end": nan, "tensile": nan}
    js = os.path.join(run.dir, "analyze.json")
    proc = subprocess.run([ddem_program, "analyze", run.dir, "--json", js],
                          stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if proc.returncode == 0:
        with open(js) as f:
            a = json.load(f)
        out.update(E=a.get("E", nan), nu=a.get("nu", nan))
    else:
        note(f"ddem analyze {run.dir}: {first_error(proc.stderr) or 'failed'}")
    if len(rows.names) and "stress_plate" in rows.names and len(rows["time"]):
        k = max(range(len(rows["time"])), key=lambda i: rows["stress_plate"][i])
        out["peak_time"] = float(rows["time"][k])
        out["peak_stress"] = float(rows["stress_plate"][k])
        out["peak_strain"] = float(rows["strain_plate"][k])
        out["broken_at_peak"] = float(rows["bonds_broken"][k])
        out["broken_end"] = float(rows["bonds_broken"][-1])
    bb = os.path.join(run.dir, "broken_bonds.h5")
    if os.path.exists(bb):
        try:
            log = ddem.read_broken_bonds(bb)
            if len(log):
                out["tensile"] = float(sum(1 for m in log.mode if m == 1)) / len(log)
        except (Failure, OSError, ImportError) as e:
            note(f"{bb}: {e}")
    return out


def report(runs, out_dir, name, petsc, ddem_program=DEFAULT_DDEM):
    lag, con = runs["lagged"], runs["converged"]
    both = lag.ok and con.ok
    t_cmp = min(lag.final("time"), con.final("time")) if both else float("nan")
    same_end = both and lag.exit_code == 0 and con.exit_code == 0

    def g(v, f="{:.6e}"):
        return f.format(v) if isinstance(v, (int, float)) and math.isfinite(v) else "-"

    def pct(v):
        return f"{100 * v:+.4f}%" if math.isfinite(v) else "-"

    rows = []
    rows.append(("state", lag.state(), con.state(), ""))
    rows.append(("final time (s)", g(lag.final("time")), g(con.final("time")), ""))
    rows.append(("steps", str(lag.steps()) if lag.ok else "-",
                 str(con.steps()) if con.ok else "-", ""))
    where = "" if same_end else f" at t={t_cmp:.4g}" if both else ""
    for col, label in (("shortening", "shortening (m)"), ("probe_ux", "probe u_x (m)")):
        a, b = (at_time(lag, col, t_cmp), at_time(con, col, t_cmp)) if both else (
            lag.final(col), con.final(col))
        rows.append((label + where, g(a), g(b), pct(rel(a, b)) if both else "-"))
    la = lag.load()[1]
    ca = con.load()[1]
    lab = (lag.load()[0] or con.load()[0] or "load").split(" (")[0]
    if both and la and ca:
        tl, tc = lag.col("time"), con.col("time")
        kl = max(i for i, t in enumerate(tl) if t <= t_cmp * (1 + 1e-12))
        kc = max(i for i, t in enumerate(tc) if t <= t_cmp * (1 + 1e-12))
        rows.append((lab + " (N)" + where, g(la[kl]), g(ca[kc]), pct(rel(la[kl], ca[kc]))))
    lm, cm = (macro_of(lag, ddem_program), macro_of(con, ddem_program)) if both else (None, None)
    if lm and cm:
        for key, label, f in (("E", "E, Bagi (Pa)", "{:.6e}"), ("nu", "nu, Bagi", "{:.6f}"),
                              ("peak_stress", "peak plate stress (Pa)", "{:.6e}"),
                              ("peak_strain", "plate strain at the peak", "{:.6e}"),
                              ("broken_at_peak", "bonds broken at the peak", "{:.0f}"),
                              ("broken_end", "bonds broken at the end", "{:.0f}"),
                              ("tensile", "tensile share of the failures", "{:.4f}")):
            rows.append((label, g(lm[key], f), g(cm[key], f), pct(rel(lm[key], cm[key]))))
    lw, cw = lag.total_wall(), con.total_wall()
    lps, cps = lag.seconds_per_step() * 1e6, con.seconds_per_step() * 1e6
    rows.append(("time loop wall time (s)" + ("" if same_end else " *"), g(lw, "{:.2f}"),
                 g(cw, "{:.2f}"),
                 f"x{cw / lw:.1f}" if same_end and lw > 0 else ""))
    if lag.wall is not None or con.wall is not None:
        rows.append(("whole run incl. mpirun (s)", g(lag.wall if lag.wall else float("nan"),
                                                     "{:.2f}"),
                     g(con.wall if con.wall else float("nan"), "{:.2f}"), ""))
    rows.append(("wall time per step (us)", g(lps, "{:.1f}"), g(cps, "{:.1f}"),
                 f"x{cps / lps:.1f}" if math.isfinite(lps) and math.isfinite(cps) and lps > 0
                 else ""))
    rows.append(("mean SNES iterations / step", "-", g(con.mean_of("solver_iterations"),
                                                       "{:.2f}"), ""))
    rows.append(("mean Krylov iterations / step", "-",
                 g(con.mean_of("solver_linear_iterations"), "{:.2f}"), ""))
    rows.append(("mean function evals / step", "1 (one force pass)",
                 g(con.mean_of("solver_function_evals"), "{:.2f}"), ""))
    w0 = max(len(r[0]) for r in rows)
    w1 = max(max(len(r[1]) for r in rows), len("lagged"))
    w2 = max(max(len(r[2]) for r in rows), len("converged"))
    lines = [f"{name}: lagged vs converged"
             + (f" (PETSc options: {petsc})" if petsc else ""),
             f"  {'':<{w0}}  {'lagged':>{w1}}  {'converged':>{w2}}  (lagged-conv)/|conv|"]
    for r in rows:
        lines.append(f"  {r[0]:<{w0}}  {r[1]:>{w1}}  {r[2]:>{w2}}  {r[3]}")
    lines.append("  (solver means over the series rows with step > 0: a sample of the steps)")
    if not same_end:
        lines.append("  * a run that stopped early has no timings.csv: its wall time is that of its "
                     "last series row (setup included), its time per step is taken between its "
                     "series rows")
    for run in (lag, con):
        if run.exit_code == 3:
            lines.append(f"  the {run.scheme} run stopped: "
                         f"{run.message or 'see ' + run.dir}")
    text = "\n".join(lines)
    print(text)
    path = os.path.join(out_dir, "compare_summary.txt")
    try:
        with open(path, "w") as f:
            f.write(text + "\n")
    except OSError as e:
        fail(f"cannot write '{path}': {e.strerror}")
    print(f"wrote {path}")
    png = os.path.join(out_dir, "compare.png")
    plot(runs, png, name)
    print(f"wrote {png}")


def unit(values, base):
    """(factor, unit label) that brings the largest |value| into [0.1, 100)."""
    big = max((abs(v) for v in values if math.isfinite(v)), default=0.0)
    choices = [(1.0, base), (1e3, "m" + base), (1e6, r"$\mu$" + base), (1e9, "n" + base)]
    for f, u in choices:
        if big * f >= 0.1:
            return f, u
    return choices[-1] if big > 0 else choices[1]


def plate_curve(run):
    """(time, step, plate displacement m, plate force N) from the run's macro.csv (a plate
    compression), or None."""
    rows = run.macro if run.ok else None
    if rows is None or "force_plate" not in rows.names or not len(rows["height"]):
        return None
    h0 = float(rows["height"][0])
    return (list(rows["time"]), list(rows["step"]), [h0 - float(h) for h in rows["height"]],
            list(rows["force_plate"]))


def plot(runs, path, name):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        fail("matplotlib is needed for the plot (apt-get install python3-matplotlib)")
    style = {"lagged": dict(color="tab:blue", ls="-", lw=1.6),
             "converged": dict(color="tab:red", ls="--", lw=1.6)}
    # Units from the finished runs (a diverged run's values are no measure).
    fin = [r for r in runs.values() if r.ok and r.exit_code == 0] or [r for r in runs.values()
                                                                       if r.ok]
    tf, tu = unit([x for r in fin for x in (r.col("time") or [])], "s")
    sf, su = unit([x for r in fin for x in (r.col("shortening") or [])], "m")
    uf, uu = unit([x for r in fin for x in (r.col("probe_ux") or [])], "m")
    fig, axes = plt.subplots(2, 3, figsize=(16, 9))
    ax = axes.ravel()

    def label(run):
        return run.scheme + ("" if run.exit_code == 0 else f" ({run.state()})")

    # 1. load vs shortening; for a plate compression (macro.csv) force vs plate displacement
    plates = {s: plate_curve(r) for s, r in runs.items()}
    shortening = any(any(r.col("shortening") or []) for r in runs.values() if r.ok)
    ylabel = None
    for run in runs.values():
        curve = plates[run.scheme]
        if curve and not shortening:
            ax[0].plot([1e3 * d for d in curve[2]], curve[3], label=label(run),
                       **style[run.scheme])
            ylabel = "force on the plate (N, macro.csv)"
            continue
        lab, load = run.load()
        sh = run.col("shortening")
        if load and sh:
            ax[0].plot([sf * s for s in sh], load, label=label(run), **style[run.scheme])
            ylabel = ylabel or lab
    plate_axes = not shortening and any(plates.values())
    ax[0].set_xlabel("plate displacement (mm)" if plate_axes else f"shortening ({su})")
    ax[0].set_ylabel(ylabel or "load (N)")
    ax[0].set_title("force vs plate displacement" if plate_axes else "load vs shortening")

    # 2. probe u_x vs time
    for run in runs.values():
        t, u = run.col("time"), run.col("probe_ux")
        if t and u:
            ax[1].plot([tf * x for x in t], [uf * x for x in u], label=label(run),
                       **style[run.scheme])
    ax[1].set_xlabel(f"time ({tu})")
    ax[1].set_ylabel(f"probe $u_x$ ({uu})")
    ax[1].set_title("probe lateral displacement")

    # 3. energies
    logy = False
    for run in runs.values():
        t = run.col("time")
        if not t:
            continue
        for col, c, nm in (("kinetic_energy", "tab:green", "kinetic"),
                           ("elastic_energy", "tab:orange", "elastic")):
            v = run.col(col)
            if v is None:
                continue
            pts = [(tf * a, b) for a, b in zip(t, v) if b > 0 and math.isfinite(b)]
            if pts:
                logy = True
                ax[2].plot([p[0] for p in pts], [p[1] for p in pts], color=c,
                           ls=style[run.scheme]["ls"], lw=1.4, label=f"{nm}, {label(run)}")
    if logy:
        ax[2].set_yscale("log")
    ax[2].set_xlabel(f"time ({tu})")
    ax[2].set_ylabel("energy (J)")
    ax[2].set_title("kinetic and elastic energy")

    # 4. solver statistics (converged)
    con = runs["converged"]
    any_solver = False
    for col, c, nm in (("solver_function_evals", "tab:purple", "function evaluations"),
                       ("solver_linear_iterations", "tab:brown", "Krylov iterations"),
                       ("solver_iterations", "tab:red", "SNES iterations")):
        t, v = con.per_step(col)
        if t:
            any_solver = True
            ax[3].plot([tf * x for x in t], v, color=c, lw=1.2, marker=".", ms=3, label=nm)
    if not any_solver:
        ax[3].text(0.5, 0.5, "no converged-scheme output", ha="center", va="center",
                   transform=ax[3].transAxes)
    ax[3].set_xlabel(f"time ({tu})")
    ax[3].set_ylabel("per step (sampled at the series rows)")
    ax[3].set_title("converged scheme: solver work per step")
    ax[3].set_ylim(bottom=0)

    # 5. wall time per step
    for run in runs.values():
        t, w = run.wall_per_step()
        pts = [(tf * a, 1e6 * b) for a, b in zip(t, w) if b > 0]
        if pts:
            ax[4].plot([p[0] for p in pts], [p[1] for p in pts], label=label(run),
                       **dict(style[run.scheme], lw=1.0))
    ax[4].set_yscale("log")
    ax[4].set_xlabel(f"time ({tu})")
    ax[4].set_ylabel(r"wall time per step ($\mu$s)")
    ax[4].set_title("cost per step (series-row differences)")

    # 6. difference lagged - converged
    lag = runs["lagged"]
    plotted = False
    if lag.ok and con.ok:
        tl = lag.col("time")
        for col, c, nm in (("shortening", "tab:blue", "shortening"),
                           ("probe_ux", "tab:red", r"probe $u_x$")):
            vl, vc = lag.col(col), con.col(col)
            if vl is None or vc is None:
                continue
            scale = max((abs(x) for x in vc if math.isfinite(x)), default=0.0)
            if scale == 0:
                continue
            # Rows at the same steps (same dt and series_every): match by step.
            sc = dict(zip(con.col("step"), vc))
            pts = [(tf * t, (a - sc[s]) / scale) for t, s, a in zip(tl, lag.col("step"), vl)
                   if s in sc and math.isfinite(a)]
            if len(pts) > 1:
                ax[5].plot([p[0] for p in pts], [100 * p[1] for p in pts], color=c, lw=1.4,
                           label=nm)
                plotted = True
        pl, pc = plates["lagged"], plates["converged"]
        if pl and pc:
            scale = max((abs(x) for x in pc[3]), default=0.0)
            fc = dict(zip(pc[1], pc[3]))
            pts = [(tf * t, (f - fc[s]) / scale) for t, s, f in zip(pl[0], pl[1], pl[3])
                   if s in fc] if scale > 0 else []
            if len(pts) > 1:
                ax[5].plot([q[0] for q in pts], [100 * q[1] for q in pts], color="tab:green",
                           lw=1.4, label="plate force (macro.csv)")
                plotted = True
    if plotted:
        ax[5].axhline(0, color="0.5", lw=0.8)
    else:
        ax[5].text(0.5, 0.5, "needs output of both runs\n(and a non-zero converged value)",
                   ha="center", va="center", transform=ax[5].transAxes)
    ax[5].set_xlabel(f"time ({tu})")
    ax[5].set_ylabel("(lagged - converged) / max|converged|  (%)")
    ax[5].set_title("difference between the schemes")

    # One run diverged, the other finished: scale the panels to the finished run, so that its
    # curves stay readable (the diverged curve leaves the frame where it blows up).
    good = [r for r in runs.values() if r.ok and r.exit_code == 0]
    bad = [r for r in runs.values() if r.ok and r.exit_code != 0]
    if len(good) == 1 and bad:
        ref = good[0]

        def span(vals, log=False):
            v = [x for x in vals if math.isfinite(x) and (x > 0 or not log)]
            if not v:
                return None
            lo, hi = min(v), max(v)
            if log:
                return lo / 10, hi * 10
            pad = 0.08 * (hi - lo) if hi > lo else (abs(hi) or 1.0) * 0.1
            return lo - pad, hi + pad

        _, load = ref.load()
        sh = ref.col("shortening")
        if load and sh:
            sx, sy = span([sf * x for x in sh]), span(load)
            if sx:
                ax[0].set_xlim(*sx)
            if sy:
                ax[0].set_ylim(*sy)
        u = ref.col("probe_ux")
        if u and span([uf * x for x in u]):
            ax[1].set_ylim(*span([uf * x for x in u]))
        e = (ref.col("kinetic_energy") or []) + (ref.col("elastic_energy") or [])
        if logy and span(e, log=True):
            ax[2].set_ylim(*span(e, log=True))
        scaled = ("\n" + "; ".join(f"the {r.scheme} run stops at t = {tf * r.final('time'):.3g} "
                                    f"{tu} ({r.state()})" for r in bad)
                  + f": the top row is scaled to the {ref.scheme} run")
    else:
        scaled = ""

    for a in ax:
        a.grid(True, alpha=0.3)
        if a.get_legend_handles_labels()[0]:
            a.legend(fontsize=8)
    fig.suptitle(f"{name}: lagged (solid) vs converged (dashed) DDEM scheme{scaled}", fontsize=12)
    fig.tight_layout()
    try:
        fig.savefig(path, dpi=110)
    except OSError as e:
        fail(f"cannot write '{path}': {e.strerror}")
    plt.close(fig)


def main():
    p = argparse.ArgumentParser(
        prog=PROG, description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="See README section 'Comparing the schemes'.")
    p.add_argument("scenario", nargs="?", help="scenario YAML")
    p.add_argument("--out", help="output directory (runs go to OUT/lagged and OUT/converged)")
    p.add_argument("--ranks", type=int, default=1, help="MPI ranks per run (default 1)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="scenario override for both runs (repeatable)")
    p.add_argument("--petsc", default="", metavar="'OPTIONS'",
                   help="PETSc options for the converged run, e.g. "
                        "--petsc='-ddem_snes_type anderson'")
    p.add_argument("--replot", metavar="DIR", help="only re-plot DIR/lagged and DIR/converged")
    p.add_argument("--ddem", default=os.environ.get("DDEM", DEFAULT_DDEM),
                   help="ddem program (default $DDEM or %(default)s)")
    p.add_argument("--mpirun", default="mpirun", help="MPI launcher (default mpirun)")
    args = p.parse_args()
    if args.replot:
        if args.scenario:
            fail("give either SCENARIO.yaml or --replot DIR, not both")
        replot(args)
    else:
        if not args.scenario:
            fail("give the scenario file (or --replot DIR)")
        if not args.out:
            fail("--out DIR is required")
        run_schemes(args)


if __name__ == "__main__":
    main_guard(main)
