#!/usr/bin/python3
"""Stability map of the lagged DDEM scheme (paper Sections 6.1-6.2, Figures 28 and 30).

  stability_map.py SPECIMEN.yaml --out DIR [--nu 0.01,0.1,0.2,0.3,0.4,0.49] [--x 0.2:2.0:10]
                   [--ranks N] [--jobs J] [--set key=value ...] [--steps-limit N] [--rho R]
  stability_map.py --from-csv DIR/stability_map.csv [--out DIR]      (re-plot only)

For every Poisson's ratio nu in --nu and every x = k_n / (E_p rho_ref) in --x, the scenario is run
with the lagged scheme (`--set scheme=lagged --set material.nu_p=nu --set material.E_p=k_n/(x rho_ref)`,
deformable particles) and classified:

  unstable  ddem exited with status 3 (its own detector: a particle moved more than half the
            smallest radius in one step, or a NaN), or the run finished but its last series row
            is not finite, or the run finished in a runaway: the final max_speed is more than
            --speed-factor (default 10) times the driving speed v_ref.
            v_ref = max(largest wall speed, final shortening / final time), so it is the plate
            speed for a plate-driven test and the mean shortening rate for a load-driven one.
  stable    the run finished (status 0) and none of the above.
  failed    any other exit status (shown in grey; the message is printed).

The kinetic/elastic energy ratio is written too, but it is not a criterion: in the BCC specimen
with k_t = 0 the lattice has no stiffness against uniaxial compression with free sides
(C11 = C12 for central nearest-neighbor springs), so the elastic energy stays near zero and the
ratio is huge in perfectly stable runs.

rho_ref is specimen.lattice.radius of the resolved scenario (the mean radius of a randomised
lattice), or --rho (required for a specimen file). k_n is material.kn.

Before the map, one 1-step run (DIR/runs/probe) resolves the scenario and reads the time step;
with --steps-limit N, time.end is reduced to N dt if it would take more steps.

Output, in DIR:
  stability_map.csv   one row per run: nu, x, E_p, exit_code, classification, final_energy_ratio,
                      wall_seconds, and final_time, steps, final_max_speed, v_ref, speed_ratio,
                      reason, run_dir
  stability_prediction.csv  (if `ddem stability` is available) per nu: `ddem stability` run once
                      at x0 (--x0, default 1.0): spectral_radius, b15, x_crit = x0 / spectral_radius
                      (the spectral radius of the lagged iteration matrix is proportional to x),
                      E_p_min_stable, omega, relaxed_factor, converged (0 if ddem reported that
                      its power iteration did not converge)
  stability_map.png   stable (o) / unstable (x) points in the (x, nu) plane, Eq. B16
                      nu = (pi/3)/x - 1, and the `ddem stability` prediction x_crit(nu)
  runs/nu<nu>_x<x>/   the ddem output of each run (snapshots off unless --set output.snapshot_every)
                      and map_result.json (its arguments and classification, written last):
                      a rerun with the same arguments reuses it, so an interrupted map resumes
"""
import argparse
import concurrent.futures
import json
import math
import os
import sys
import threading

import ddem
from ddem import (Failure, fail, fmt, main_guard, make_dir, note, read_records, read_scenario,
                  say, write_csv)
from ddem.runner import Launcher, find_program, first_error, time_step_of

PROG = os.path.basename(sys.argv[0])
HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT_DDEM = os.path.join(os.path.dirname(HERE), "build", "ddem")

MAP_COLUMNS = ["nu", "x", "E_p", "exit_code", "classification", "final_energy_ratio",
               "wall_seconds", "final_time", "steps", "final_max_speed", "v_ref", "speed_ratio",
               "reason", "run_dir"]
PRED_COLUMNS = ["nu", "x0", "E_p", "spectral_radius", "b15", "x_crit", "E_p_min_stable",
                "omega", "relaxed_factor", "converged"]
DIGITS = 10  # significant digits of the numbers in --set overrides and the CSV files


# ---------------------------------------------------------------------------------------------
# Argument parsing helpers


def parse_nu(text):
    try:
        vals = [float(t) for t in text.split(",") if t.strip()]
    except ValueError:
        fail(f"--nu: '{text}' is not a comma-separated list of numbers")
    if not vals:
        fail("--nu: give at least one value")
    for v in vals:
        if not (-1.0 < v < 0.5):
            fail(f"--nu: {v:g} is outside (-1, 0.5)")
    return sorted(set(vals))


def parse_x(text):
    """start:stop:n (n values, both ends included) or a comma-separated list."""
    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            fail(f"--x: '{text}': expected start:stop:count, e.g. 0.2:2.0:10")
        try:
            a, b = float(parts[0]), float(parts[1])
            n = int(parts[2])
        except ValueError:
            fail(f"--x: '{text}': expected start:stop:count with an integer count")
        if n < 1:
            fail(f"--x: '{text}': the count must be at least 1")
        if n == 1:
            vals = [a]
        else:
            vals = [a + (b - a) * k / (n - 1) for k in range(n)]
    else:
        try:
            vals = [float(t) for t in text.split(",") if t.strip()]
        except ValueError:
            fail(f"--x: '{text}' is neither start:stop:count nor a list of numbers")
    if not vals:
        fail("--x: give at least one value")
    for v in vals:
        if not (math.isfinite(v) and v > 0):
            fail(f"--x: {v:g} is not a positive number (x = k_n / (E_p rho))")
    return sorted(set(round(v, 12) for v in vals))



# ---------------------------------------------------------------------------------------------
# Reading ddem output


def as_number(v, what):
    """YAML numbers as ddem writes them ('1e+08' is a string to PyYAML)."""
    if isinstance(v, bool) or v is None:
        fail(f"resolved scenario: {what} is not a number")
    try:
        return float(v)
    except (TypeError, ValueError):
        fail(f"resolved scenario: {what} = '{v}' is not a number")


def read_series_rows(run_dir):
    """(header, rows as lists of floats) of a run's series.csv; (None, []) if it is missing or
    cannot be read."""
    try:
        series = ddem.Run(run_dir).series
    except Failure:
        return None, []
    if series is None:
        return None, []
    return series.names, [list(r.values()) for r in series.rows()]


# ---------------------------------------------------------------------------------------------
# The map


def run_key(nu, x):
    return f"nu{nu:g}_x{x:.6g}"


def classify(exit_code, header, rows, wall_speed, speed_factor):
    """(classification, reason, final dict)."""
    final = {"final_energy_ratio": float("nan"), "final_time": float("nan"), "steps": 0,
             "final_max_speed": float("nan"), "v_ref": float("nan"), "speed_ratio": float("nan")}
    if header and rows:
        last = dict(zip(header, rows[-1]))
        final["final_energy_ratio"] = last.get("energy_ratio", float("nan"))
        final["final_time"] = last.get("time", float("nan"))
        final["steps"] = int(last["step"]) if math.isfinite(last.get("step", float("nan"))) else 0
        final["final_max_speed"] = last.get("max_speed", float("nan"))
        t = last.get("time", 0.0)
        rate = abs(last.get("shortening", 0.0)) / t if t > 0 else 0.0
        v_ref = max(wall_speed, rate if math.isfinite(rate) else 0.0)
        final["v_ref"] = v_ref
        if v_ref > 0 and math.isfinite(final["final_max_speed"]):
            final["speed_ratio"] = final["final_max_speed"] / v_ref
    if exit_code == 3:
        return "unstable", "ddem detected instability (exit 3)", final
    if exit_code != 0:
        return "failed", f"exit status {exit_code}", final
    if not (header and rows):
        return "failed", "no series.csv", final
    last = rows[-1]
    if not all(math.isfinite(v) for v in last):
        return "unstable", "non-finite values in the last series row", final
    if math.isfinite(final["speed_ratio"]) and final["speed_ratio"] > speed_factor:
        return ("unstable",
                f"runaway: final max_speed {final['final_max_speed']:.3g} m/s > "
                f"{speed_factor:g} x v_ref {final['v_ref']:.3g} m/s", final)
    return "stable", "", final


def run_map(args):
    nus = parse_nu(args.nu)
    xs = parse_x(args.x)
    if args.jobs < 1:
        fail("--jobs must be at least 1")
    if args.ranks < 1:
        fail("--ranks must be at least 1")
    if not (args.speed_factor > 0):
        fail("--speed-factor must be positive")
    if args.steps_limit is not None and args.steps_limit < 1:
        fail("--steps-limit must be at least 1")
    if args.rho is not None and not (args.rho > 0):
        fail("--rho must be positive")
    scenario = args.specimen
    if not os.path.isfile(scenario):
        fail(f"scenario '{scenario}' does not exist")
    scenario = os.path.abspath(scenario)
    reserved = {"output.directory", "material.E_p", "material.nu_p", "scheme",
                "material.deformable"}
    for s in args.set:
        if "=" not in s:
            fail(f"--set '{s}': expected key=value")
        key = s.split("=", 1)[0].strip()
        if key in reserved:
            fail(f"--set {key} is chosen by this script")
    out_dir = os.path.abspath(args.out)
    runs_dir = os.path.join(out_dir, "runs")
    make_dir(runs_dir)
    ddem_path = find_program(args.ddem, "ddem program", "--ddem")
    runner = Launcher(ddem_path, find_program(args.mpirun, "MPI launcher", "--mpirun"),
                      args.ranks)

    # Snapshots off by default (the user's --set comes after and can turn them on).
    user_sets = ["output.snapshot_every=1000000000"] + list(args.set)
    fixed = ["scheme=lagged", "material.deformable=true", "output.progress=false"]

    def ddem_args(extra_sets, run_dir, quiet=True):
        a = ["run", scenario, "--overwrite"]  # the run directories are this script's
        for s in user_sets + fixed + extra_sets + [f"output.directory={run_dir}"]:
            a += ["--set", s]
        if quiet:
            a.append("--quiet")
        return a

    # 1. Probe: resolve the scenario, read dt (one step, E_p placeholder that is always valid).
    probe_dir = os.path.join(runs_dir, "probe")
    proc, _, cmd = runner.run(ddem_args(["material.E_p=1e11", "time.end=1e-30"], probe_dir,
                                        quiet=False), ranks=1)
    if proc.returncode != 0:
        fail(f"the scenario does not run: {first_error(proc.stderr)}")
    dt = time_step_of(proc.stdout)
    if dt is None:
        fail("cannot read the time step from ddem's output (is it the ddem program?)")
    sc = read_scenario(os.path.join(probe_dir, "scenario.resolved.yaml"))
    mat = sc.get("material") or {}
    kn = as_number(mat.get("kn"), "material.kn")
    spec = sc.get("specimen") or {}
    if args.rho is not None:
        rho = args.rho
    elif isinstance(spec.get("lattice"), dict) and "radius" in spec["lattice"]:
        rho = as_number(spec["lattice"]["radius"], "specimen.lattice.radius")
    else:
        fail("the specimen is a particle file: give the reference radius with --rho")
    # The probe ran with time.end = 1e-30; the real end is the user's (--set or the file).
    t_end = None
    for s in args.set:
        if s.split("=", 1)[0].strip() == "time.end":
            t_end = s.split("=", 1)[1]
    if t_end is None:
        sc_user = read_scenario(scenario)
        t_end = (sc_user.get("time") or {}).get("end")
    t_end = as_number(t_end, "time.end")
    if not (t_end > 0):
        fail(f"time.end = {t_end:g} is not positive")
    steps = math.ceil(t_end / dt)
    time_sets = []
    if args.steps_limit is not None and steps > args.steps_limit:
        new_end = args.steps_limit * dt
        note(f"--steps-limit {args.steps_limit}: time.end {t_end:g} s -> {new_end:.6g} s")
        t_end, steps = new_end, args.steps_limit
        time_sets = [f"time.end={fmt(new_end, DIGITS)}"]
    wall_speed = 0.0
    for w in sc.get("walls") or []:
        v = [as_number(c, "walls.velocity") for c in (w.get("velocity") or [0, 0, 0])]
        wall_speed = max(wall_speed, math.sqrt(sum(c * c for c in v)))

    title = os.path.basename(scenario) + (f" ({sc['title']})" if sc.get("title") else "")
    say(f"{title}")
    say(f"  k_n = {kn:g} N/m, rho_ref = {rho:g} m, dt = {dt:.4g} s, {steps} steps to "
        f"t = {t_end:.4g} s per run; {len(nus)} x {len(xs)} = {len(nus) * len(xs)} runs, "
        f"{args.ranks} rank(s) each, {args.jobs} at once")
    say(f"  runaway criterion: final max_speed > {args.speed_factor:g} x v_ref, "
        f"v_ref = max(wall speed {wall_speed:g} m/s, final shortening / final time)")

    # 2. The runs.
    points = [(nu, x) for nu in nus for x in xs]
    results = {}
    counter = {"done": 0}
    counter_lock = threading.Lock()
    abort = threading.Event()

    def one(point):
        nu, x = point
        if abort.is_set():
            return None
        E_p = kn / (x * rho)
        run_dir = os.path.join(runs_dir, run_key(nu, x))
        run_args = ddem_args(time_sets + [f"material.nu_p={fmt(nu, DIGITS)}",
                                          f"material.E_p={fmt(E_p, DIGITS)}"], run_dir)
        done = reuse_run(run_dir, run_args, args.speed_factor)
        if done is not None:
            with counter_lock:
                counter["done"] += 1
            say(f"  [{counter['done']}/{len(points)}] nu = {nu:<5g} x = {x:<8.4g}: "
                f"{done['classification']} (reused {os.path.relpath(run_dir, out_dir)})")
            return done
        series = os.path.join(run_dir, "series.csv")
        for stale in (series, os.path.join(run_dir, RESULT_FILE)):
            if os.path.exists(stale):
                os.remove(stale)  # a failed run must not leave an old result behind
        proc, wall, cmd = runner.run(run_args)
        header, rows = read_series_rows(run_dir)
        cls, reason, final = classify(proc.returncode, header, rows, wall_speed,
                                      args.speed_factor)
        row = {"nu": nu, "x": x, "E_p": E_p, "exit_code": proc.returncode,
               "classification": cls, "wall_seconds": wall, "reason": reason,
               "run_dir": os.path.relpath(run_dir, out_dir)}
        row.update(final)
        if proc.returncode in (0, 3):
            store_run(run_dir, run_args, args.speed_factor, row)
        with counter_lock:
            counter["done"] += 1
            k = counter["done"]
        say(f"  [{k}/{len(points)}] nu = {nu:<5g} x = {x:<8.4g} E_p = {E_p:.4g} Pa: {cls:<8s} "
            f"({wall:.1f} s{', ' + reason if reason else ''})")
        if proc.returncode not in (0, 3):
            note(f"  nu = {nu:g}, x = {x:g}: {first_error(proc.stderr)}")
            if proc.returncode == 2:
                abort.set()
        return row

    try:
        with concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs) as pool:
            for row in pool.map(one, points):
                if row is not None:
                    results[(row["nu"], row["x"])] = row
    except KeyboardInterrupt:
        abort.set()
        raise
    table = [results[p] for p in points if p in results]
    csv_path = os.path.join(out_dir, "stability_map.csv")
    write_table(csv_path, MAP_COLUMNS, table)
    say(f"wrote {csv_path}")
    if abort.is_set():
        fail("ddem rejected the input (exit 2); the runs were stopped")

    # 3. Prediction with `ddem stability` (optional).
    pred = []
    if not args.no_predict:
        pred = predict(runner, scenario, user_sets, nus, args.x0, kn, rho, runs_dir,
                       args.stability_iterations, args.stability_set)
        if pred:
            p_path = os.path.join(out_dir, "stability_prediction.csv")
            write_table(p_path, PRED_COLUMNS, pred)
            say(f"wrote {p_path}")
    print_map(table, pred)
    png = os.path.join(out_dir, "stability_map.png")
    plot(table, pred, png, f"{os.path.basename(scenario)}: lagged-scheme stability map\n"
                           f"k_n = {kn:g} N/m, rho_ref = {rho:g} m, {steps} steps per run "
                           f"(t = {t_end:.3g} s)")
    say(f"wrote {png}")


RESULT_FILE = "map_result.json"


def reuse_run(run_dir, run_args, speed_factor):
    """The row of a finished run in run_dir made with the same ddem arguments, or None.
    Written last (atomically) by store_run, so a run interrupted half-way is never reused."""
    path = os.path.join(run_dir, RESULT_FILE)
    try:
        with open(path) as f:
            stored = json.load(f)
    except (OSError, ValueError):
        return None
    if stored.get("args") != run_args or stored.get("speed_factor") != speed_factor:
        return None
    return stored.get("row")


def store_run(run_dir, run_args, speed_factor, row):
    path = os.path.join(run_dir, RESULT_FILE)
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump({"args": run_args, "speed_factor": speed_factor, "row": row}, f, indent=1)
    os.replace(tmp, path)


def predict(runner, scenario, user_sets, nus, x0, kn, rho, runs_dir, iterations=None,
            extra_sets=()):
    """`ddem stability` once per nu at x0; [] (with a warning) if it is not available."""
    if not (x0 > 0):
        fail("--x0 must be positive")
    out = []
    E_p = kn / (x0 * rho)
    for nu in nus:
        csv_path = os.path.join(runs_dir, f"stability_nu{nu:g}.csv")
        if os.path.exists(csv_path):
            os.remove(csv_path)
        a = ["stability", scenario]
        for s in user_sets + list(extra_sets) + ["scheme=lagged", "material.deformable=true",
                              f"material.nu_p={fmt(nu, DIGITS)}",
                              f"material.E_p={fmt(E_p, DIGITS)}",
                              f"output.directory={os.path.join(runs_dir, 'stability')}"]:
            a += ["--set", s]
        a += ["--csv", csv_path]
        if iterations is not None:
            a += ["--iterations", str(iterations)]
        proc, _, _ = runner.run(a, ranks=1)
        if proc.returncode != 0:
            msg = first_error(proc.stderr + proc.stdout)
            if "unknown command" in msg:
                note("warning: this ddem has no 'stability' command; the prediction curve is "
                     "left out")
            else:
                note(f"warning: 'ddem stability' failed at nu = {nu:g}: {msg}; the prediction "
                     "curve is left out")
            return []
        try:
            r = read_records(csv_path, ["spectral_radius"], ["spectral_radius"])[0]
            rad = r["spectral_radius"]
        except Failure as e:
            note(f"warning: cannot read '{csv_path}' from 'ddem stability' ({e}); the prediction "
                 "curve is left out")
            return []

        def get(k):
            try:
                return float(r.get(k, "nan"))
            except ValueError:
                return float("nan")

        converged = "NOT converged" not in proc.stdout
        if not converged:
            note(f"warning: 'ddem stability' at nu = {nu:g}: the power iteration did not "
                 "converge (its estimate may be far off; try --stability-iterations)")
        out.append({"nu": nu, "x0": x0, "converged": int(converged), "E_p": E_p,
                    "spectral_radius": rad, "b15": get("b15"),
                    "x_crit": x0 / rad if rad > 0 else float("inf"),
                    "E_p_min_stable": get("E_p_min_stable"), "omega": get("omega"),
                    "relaxed_factor": get("relaxed_factor")})
    return out


# ---------------------------------------------------------------------------------------------
# CSV, table and plot


def write_table(path, columns, rows):
    """stability_map.csv or stability_prediction.csv: floats with DIGITS digits."""
    write_csv(path, columns, [[fmt(r[c], DIGITS) if isinstance(r[c], float) else r[c]
                               for c in columns] for r in rows])


def read_csv(path, columns, numeric):
    """Rows of a stability_map.csv or stability_prediction.csv written by this script."""
    if os.path.isdir(path):
        fail(f"'{path}' is a directory; give the CSV file")
    return read_records(path, columns, numeric)


def b16_x(nu):
    """x on the Eq. B16 limit: 3 x (1 + nu) / pi = 1."""
    return (math.pi / 3.0) / (1.0 + nu)


def print_map(table, pred):
    nus = sorted({r["nu"] for r in table})
    xs = sorted({r["x"] for r in table})
    by = {(r["nu"], r["x"]): r for r in table}
    sym = {"stable": "o", "unstable": "x", "failed": "?"}
    say("\n  stability map (o stable, x unstable, ? failed); columns: x = k_n/(E_p rho_ref)")
    say("  nu     x_B16  " + " ".join(f"{x:>6.3g}" for x in xs))
    for nu in nus:
        cells = " ".join(f"{sym.get(by[(nu, x)]['classification'], '?') if (nu, x) in by else ' ':>6s}"
                         for x in xs)
        say(f"  {nu:<5g} {b16_x(nu):6.3f}  {cells}")
    # Measured limit: between the largest stable x and the smallest unstable x.
    say("\n  nu     measured x_crit in          Eq. B16 x_crit" +
        ("   ddem stability x_crit" if pred else ""))
    pmap = {p["nu"]: p for p in pred}
    for nu in nus:
        rows = [by[(nu, x)] for x in xs if (nu, x) in by]
        st = [r["x"] for r in rows if r["classification"] == "stable"]
        un = [r["x"] for r in rows if r["classification"] == "unstable"]
        lo = max(st) if st else None
        hi = min(un) if un else None
        if lo is not None and hi is not None and lo < hi:
            rng = f"({lo:.3g}, {hi:.3g})"
        elif lo is not None and hi is None:
            rng = f"> {lo:.3g}"
        elif hi is not None and lo is None:
            rng = f"< {hi:.3g}"
        elif lo is not None:
            rng = "not monotonic"
        else:
            rng = "-"
        line = f"  {nu:<5g}  {rng:<26s} {b16_x(nu):.4f}"
        if nu in pmap:
            line += f"           {pmap[nu]['x_crit']:.4f}"
        say(line)


def plot(table, pred, path, title):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        fail("matplotlib is needed for the plot (apt-get install python3-matplotlib)")
    fig, ax = plt.subplots(figsize=(8, 6.8))
    xs = [r["x"] for r in table]
    xmin, xmax = min(xs), max(xs)
    pad = 0.05 * (xmax - xmin if xmax > xmin else xmax)
    lo, hi = max(xmin - pad, 1e-6), xmax + pad
    # Eq. B16 (simple cubic theory).
    n = 400
    cx = [lo + (hi - lo) * k / (n - 1) for k in range(n)]
    cy = [(math.pi / 3.0) / x - 1.0 for x in cx]
    ax.plot(cx, cy, "-", color="tab:blue", lw=1.8,
            label=r"Eq. B16: $\nu_p = (\pi/3)\,/\,x - 1$ (simple cubic theory)")
    if pred:
        p = sorted(pred, key=lambda r: r["nu"])
        bad = [r for r in p if str(r.get("converged", "1")).strip() in ("0", "0.0")]
        label = r"ddem stability: $x_0\,/\,\rho(B)$ at each $\nu_p$"
        if bad:
            label += f"\n(power iteration not converged at {len(bad)} of {len(p)})"
        ax.plot([r["x_crit"] for r in p], [r["nu"] for r in p], "--s", color="tab:purple",
                ms=5, lw=1.5, label=label)
    styles = {"stable": dict(marker="o", mfc="none", mec="tab:green", ms=9, mew=1.8, ls="none"),
              "unstable": dict(marker="x", color="tab:red", ms=9, mew=2.0, ls="none"),
              "failed": dict(marker="s", mfc="none", mec="grey", ms=8, mew=1.5, ls="none")}
    for cls, st in styles.items():
        sel = [r for r in table if r["classification"] == cls]
        if sel:
            ax.plot([r["x"] for r in sel], [r["nu"] for r in sel], label=f"{cls} ({len(sel)})",
                    **st)
    nus = [r["nu"] for r in table]
    ymin, ymax = min(nus + [0.0]), max(nus + [0.5])
    ax.set_xlim(lo, hi)
    ax.set_ylim(ymin - 0.03, ymax + 0.03)
    ax.set_xlabel(r"$x = k_n\,/\,(E_p\,\rho_{ref})$   (smaller x: stiffer particles, more stable)")
    ax.set_ylabel(r"particle Poisson's ratio $\nu_p$")
    ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.11), ncol=2, fontsize=8,
              frameon=False)
    fig.tight_layout()
    try:
        fig.savefig(path, dpi=120)
    except OSError as e:
        fail(f"cannot write '{path}': {e.strerror}")
    plt.close(fig)


def replot(args):
    path = args.from_csv
    table = read_csv(path, ["nu", "x", "classification"], ["nu", "x"])
    for r in table:
        if r["classification"] not in ("stable", "unstable", "failed"):
            fail(f"'{path}': classification '{r['classification']}' is not stable, unstable or "
                 "failed")
    out_dir = os.path.abspath(args.out) if args.out else os.path.dirname(os.path.abspath(path))
    make_dir(out_dir)
    pred = []
    p_path = os.path.join(os.path.dirname(os.path.abspath(path)), "stability_prediction.csv")
    if os.path.exists(p_path) and not args.no_predict:
        pred = read_csv(p_path, ["nu", "x_crit"], ["nu", "x_crit"])
        say(f"read {p_path}")
    print_map(table, pred)
    png = os.path.join(out_dir, "stability_map.png")
    shown = os.path.join(os.path.basename(os.path.dirname(os.path.abspath(path))),
                         os.path.basename(path))
    plot(table, pred, png, f"lagged-scheme stability map ({shown})")
    say(f"wrote {png}")


def main():
    p = argparse.ArgumentParser(
        prog=PROG, description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="See the module docstring (head -60 " + os.path.abspath(__file__) + ") and README "
               "section 'Stability map'.")
    p.add_argument("specimen", nargs="?", help="scenario YAML (not with --from-csv)")
    p.add_argument("--nu", default="0.01,0.1,0.2,0.3,0.4,0.49",
                   help="Poisson's ratios, comma-separated (default %(default)s)")
    p.add_argument("--x", default="0.2:2.0:10",
                   help="x = k_n/(E_p rho_ref): start:stop:count (ends included) or a list "
                        "(default %(default)s)")
    p.add_argument("--out", help="output directory (required unless --from-csv)")
    p.add_argument("--ranks", type=int, default=1, help="MPI ranks per run (default 1)")
    p.add_argument("--jobs", type=int, default=1, help="runs at once (default 1)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="scenario override passed to every run (repeatable)")
    p.add_argument("--steps-limit", type=int, metavar="N",
                   help="at most N time steps per run (time.end is shortened to N dt)")
    p.add_argument("--rho", type=float, help="reference radius rho_ref (default: "
                                             "specimen.lattice.radius)")
    p.add_argument("--speed-factor", type=float, default=10.0,
                   help="runaway if the final max_speed exceeds this times v_ref (default 10)")
    p.add_argument("--x0", type=float, default=1.0,
                   help="x at which `ddem stability` is evaluated for each nu (default 1.0)")
    p.add_argument("--no-predict", action="store_true", help="skip `ddem stability`")
    p.add_argument("--stability-iterations", type=int, metavar="N",
                   help="passed to `ddem stability --iterations`")
    p.add_argument("--stability-set", action="append", default=[], metavar="KEY=VALUE",
                   help="extra override for `ddem stability` only (repeatable), e.g. "
                        "--stability-set 'walls=[]'")
    p.add_argument("--from-csv", metavar="CSV", help="only re-plot an existing stability_map.csv")
    p.add_argument("--ddem", default=os.environ.get("DDEM", DEFAULT_DDEM),
                   help="ddem program (default $DDEM or %(default)s)")
    p.add_argument("--mpirun", default="mpirun", help="MPI launcher (default mpirun)")
    args = p.parse_args()
    if args.from_csv:
        if args.specimen:
            fail("give either SPECIMEN.yaml or --from-csv, not both")
        replot(args)
    else:
        if not args.specimen:
            fail("give the scenario file (or --from-csv)")
        if not args.out:
            fail("--out DIR is required")
        run_map(args)


if __name__ == "__main__":
    main_guard(main)
