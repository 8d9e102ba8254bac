#!/usr/bin/python3
"""Cost of a converged step against a lagged step, measured side by side in one run.

  converged_cost.py --out DIR [--ranks 1,2]
                    [--cases c09,c3,lattice216k,plates,plates_loaded]
                    [--jacobians assembled,contact_operator] [--steps N] [--petsc '...']
                    [--tolerance RTOL] [--plates-specimen FILE] [--repeats N]
                    [--series-every N] [--ddem PATH]

For every case and rank count it runs the same scenario twice, `scheme=lagged` and
`scheme=converged` once per --jacobians entry (converged.jacobian; default: the scenario's),
each with PETSc's -log_view and --petsc (and --tolerance as converged.tolerance), one after
the other, and
reads summary.txt (phase times, max over ranks, and the converged runs' residual evaluations
and linear iterations per step) and the -log_view table (time in the Jacobian assembly,
preconditioner set-up, Krylov solves and residual evaluations). The series gets a row every
--series-every steps (default 100, as a long run's output would: a row's diagnostics cost a
pass over the pairs in either scheme).

Cases:
  c09          Section 5.1 specimen (examples/simple_cubic/deformable_E2.0e11.yaml, 1,620
               particles) with E_p for c (1 + nu_p) = 0.9 (lagged stable, rho(B) about 0.9)
  c3           the same at c (1 + nu_p) = 3; the lagged run uses lagged.relaxation = 0.4 (the
               plain lagged scheme diverges there; the cost of a lagged step does not depend
               on the relaxation)
  lattice216k  examples/scaling/lattice_216k.yaml, 216,000 particles
  plates       examples/specimens/specimen1_packing.yaml: the Section 5.2 specimen 1 packing
               (dense, porosity 0.246, bonded) compressed between two rigid plates; with
               --plates-specimen FILE on that file instead of a packing generated per run
  plates_loaded  the same specimen under load: run lagged to t = 0.1 ms once (a checkpoint
               kept in DIR/plates_loaded_start), then both schemes restarted from there for
               the steps measured (the first steps from rest carry the plates' start-up wave);
               needs --plates-specimen

Per-step time = the sum of the phase times without output, divided by the steps. With
--repeats N the lagged and converged runs of a case alternate N times and each keeps its
fastest run (this machine is shared: compare minima of alternating runs). Writes
DIR/converged_cost.csv and prints a Markdown table (the one in docs/schemes.md).
"""
import argparse
import csv
import math
import os
import shlex
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
from ddem.runner import mpi_env  # noqa: E402

KN, RHO, NU = 1.0e8, 1.0e-3, 0.33


def young_for(c_times_1_plus_nu):
    return 3 * KN * (1 + NU) / (math.pi * RHO * c_times_1_plus_nu)


def cases(steps, specimen=None):
    """name -> (label, scenario, common overrides, lagged-only overrides)."""
    sc51 = os.path.join(ROOT, "examples/simple_cubic/deformable_E2.0e11.yaml")
    dt51 = 4.56e-8  # the auto time step of the Section 5.1 specimen, s
    n51 = steps or 2000
    return {
        "c09": ("Section 5.1, 1,620 particles, c (1 + nu_p) = 0.9", sc51,
                [f"material.E_p={young_for(0.9):.6e}", f"time.end={n51 * dt51:.4e}"], []),
        "c3": ("Section 5.1, 1,620 particles, c (1 + nu_p) = 3", sc51,
               [f"material.E_p={young_for(3.0):.6e}", f"time.end={n51 * dt51:.4e}"],
               ["lagged.relaxation=0.4"]),
        "lattice216k": ("lattice 216k, 216,000 particles",
                        os.path.join(ROOT, "examples/scaling/lattice_216k.yaml"),
                        [f"time.end={(steps or 200) * dt51:.4e}"], []),
        "plates": ("specimen 1 dense packing (11,243 particles) between plates",
                   os.path.join(ROOT, "examples/specimens/specimen1_packing.yaml"),
                   [f"time.end={(steps or 200) * 2.0e-8:.4e}"]
                   + ([f"specimen={{file: {os.path.abspath(specimen)}}}"] if specimen else []),
                   []),  # dt about 2e-8 s
        # Restarted from LOADED_START (main() makes it): time.end is the start's plus the steps.
        "plates_loaded": ("specimen 1 dense packing between plates, loaded (from 0.1 ms)",
                          os.path.join(ROOT, "examples/specimens/specimen1_packing.yaml"),
                          [f"time.end={LOADED_START + (steps or 445) * 8.988e-9:.6e}"], []),
    }


LOADED_START = 1.0e-4  # s: the plates_loaded case's checkpoint time


def read_summary(path):
    """(steps, per-phase seconds dict, (residual evaluations, linear iterations) per step of
    the strain solves, NaN for the lagged scheme) from summary.txt."""
    steps, phases, solves = None, {}, (float("nan"), float("nan"))
    with open(path) as f:
        for line in f:
            line = line.strip()
            if line.startswith("wall time"):
                steps = int(line.split(",")[1].split()[0])
            if line.startswith("phase times"):
                words = line.split(":", 1)[1].split()
                phases = {words[k]: float(words[k + 1]) for k in range(0, len(words) - 1, 2)}
            if line.startswith("strain solves:"):
                words = line.split(":", 1)[1].replace(",", " ").split()
                solves = (float(words[0]), float(words[3]))
    return steps, phases, solves


def read_log_view(text):
    """event -> max time (s) from PETSc's -log_view table."""
    events = {}
    for line in text.splitlines():
        w = line.split()
        if len(w) > 4 and w[0] in ("DdemJacAssemble", "PCSetUp", "KSPSolve", "SNESFunctionEval",
                                   "SNESSolve"):
            try:
                events[w[0]] = float(w[3])
            except ValueError:
                pass
    return events


def loaded_checkpoint(args):
    """The plates_loaded case's start: specimen 1 run lagged to LOADED_START (made once)."""
    out = os.path.join(args.out, "plates_loaded_start")
    ck = os.path.join(out, "checkpoint.h5")
    if os.path.exists(ck):
        return ck
    if not args.plates_specimen:
        sys.exit("converged_cost.py: the plates_loaded case needs --plates-specimen FILE")
    cmd = ["mpirun", "-n", "1", args.ddem, "run",
           os.path.join(ROOT, "examples/specimens/specimen1_packing.yaml"), "--quiet",
           "--set", f"output.directory={out}", "--set", "output.snapshot_every=100000000",
           "--set", f"specimen={{file: {os.path.abspath(args.plates_specimen)}}}",
           "--set", "scheme=lagged", "--set", f"time.end={LOADED_START:.6e}",
           "--set", "checkpoint.every=100000000"]
    proc = subprocess.run(cmd, env=mpi_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          text=True)
    if proc.returncode != 0 or not os.path.exists(ck):
        sys.exit(f"converged_cost.py: the loaded start failed ({proc.returncode}): "
                 f"{' '.join(cmd)}\n{proc.stderr[-3000:]}")
    return ck


def run_one(args, scenario, overrides, out_dir, ranks, petsc, restart=None):
    source = ["--restart", restart] if restart else [scenario]
    cmd = (["mpirun", "-n", str(ranks), "--oversubscribe", "--bind-to", "none", args.ddem, "run"]
           + source + ["--quiet", "--set", f"output.directory={out_dir}",
                       "--set", f"output.series_every={args.series_every}",
                       "--set", "output.snapshot_every=100000000"])
    for o in overrides:
        cmd += ["--set", o]
    if petsc:
        cmd += ["--"] + petsc
    t0 = time.monotonic()
    proc = subprocess.run(cmd, env=mpi_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          text=True)
    if proc.returncode != 0:
        sys.exit(f"converged_cost.py: run failed ({proc.returncode}): {' '.join(cmd)}\n"
                 f"{proc.stderr[-3000:]}")
    steps, phases, solves = read_summary(os.path.join(out_dir, "summary.txt"))
    compute = sum(v for k, v in phases.items() if k != "output")
    return {"steps": steps, "per_step": compute / steps, "phases": phases,
            "log": read_log_view(proc.stdout), "wall": time.monotonic() - t0, "solves": solves}


def cost_row(label, ranks, lag, con):
    fev, lin = con["solves"]
    solve = con["phases"].get("solve", float("nan"))
    log = con["log"]
    # An event -log_view does not list never ran (the weighted CG path assembles nothing).
    share = lambda e: log.get(e, 0.0) / solve if solve > 0 and log else float("nan")
    return {"case": label, "ranks": ranks, "steps": con["steps"],
            "lagged_ms": 1e3 * lag["per_step"], "converged_ms": 1e3 * con["per_step"],
            "ratio": con["per_step"] / lag["per_step"], "linear_its": lin,
            "function_evals": fev, "assembly": share("DdemJacAssemble"),
            "pc_setup": share("PCSetUp"), "krylov": share("KSPSolve"),
            "residual": share("SNESFunctionEval")}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--ranks", default="1,2")
    ap.add_argument("--cases", default="c09,c3,lattice216k,plates")
    ap.add_argument("--steps", type=int, default=0, help="steps per run (default per case)")
    ap.add_argument("--petsc", default="", help="PETSc options of the converged runs")
    ap.add_argument("--tolerance", type=float, default=None,
                    help="converged.tolerance of the converged runs (default: the scenario's, 1e-10)")
    ap.add_argument("--jacobians", default="",
                    help="converged.jacobian values to compare (default: the scenario's)")
    ap.add_argument("--repeats", type=int, default=1,
                    help="alternating lagged/converged runs per case; the minimum of each")
    ap.add_argument("--series-every", type=int, default=100,
                    help="steps between series rows (default 100)")
    ap.add_argument("--ddem", default=os.path.join(ROOT, "build", "ddem"))
    ap.add_argument("--plates-specimen", default=None,
                    help="the plates case on this particle file (from `ddem generate "
                         "examples/specimens/specimen1_packing.yaml --out FILE`) instead of "
                         "generating the packing in every run")
    args = ap.parse_args()
    if args.repeats < 1:
        ap.error("--repeats: expected a whole number >= 1")
    if args.tolerance is not None and not 0 < args.tolerance < 1:
        ap.error("--tolerance: expected a number in (0, 1)")
    tolerance = [f"converged.tolerance={args.tolerance!r}"] if args.tolerance is not None else []
    table = cases(args.steps, args.plates_specimen)
    rows = []
    for name in args.cases.split(","):
        label, scenario, common, lagged_only = table[name]
        restart = loaded_checkpoint(args) if name == "plates_loaded" else None
        for ranks in [int(r) for r in args.ranks.split(",")]:
            base = os.path.join(args.out, f"{name}_np{ranks}")
            jacobians = args.jacobians.split(",") if args.jacobians else [""]
            fastest = lambda old, new: new if old is None or new["per_step"] < old["per_step"] \
                else old
            lag, con = None, {jac: None for jac in jacobians}
            for r in range(args.repeats):
                tag = f"_r{r}" if args.repeats > 1 else ""
                lag = fastest(lag, run_one(args, scenario,
                                           common + ["scheme=lagged"] + lagged_only,
                                           base + "_lagged" + tag, ranks, [], restart))
                for jac in jacobians:
                    extra = ([f"converged.jacobian={jac}"] if jac else []) + tolerance
                    con[jac] = fastest(con[jac], run_one(
                        args, scenario, common + ["scheme=converged"] + extra,
                        base + "_converged" + (f"_{jac}" if jac else "") + tag, ranks,
                        ["-log_view"] + shlex.split(args.petsc), restart))
            for jac in jacobians:
                rows.append(cost_row(label + (f" [{jac}]" if jac else ""), ranks, lag, con[jac]))
                print(f"{name} np={ranks} {jac}: {rows[-1]}", file=sys.stderr)
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "converged_cost.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)
    if args.repeats > 1:
        print(f"(per step: the fastest of {args.repeats} alternating runs of each scheme)")
    print("| case | ranks | steps | lagged ms/step | converged ms/step | converged / lagged | "
          "linear its/step | residual evals/step | assembly | PC set-up | Krylov | residuals |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['case']} | {r['ranks']} | {r['steps']} | {r['lagged_ms']:.3g} | "
              f"{r['converged_ms']:.3g} | {r['ratio']:.2f} | {r['linear_its']:.2f} | "
              f"{r['function_evals']:.2f} | {100 * r['assembly']:.0f}% | "
              f"{100 * r['pc_setup']:.0f}% | {100 * r['krylov']:.0f}% | "
              f"{100 * r['residual']:.0f}% |")


if __name__ == "__main__":
    main()
