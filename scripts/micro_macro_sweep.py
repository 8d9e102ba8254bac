#!/usr/bin/python3
"""Micro-macro study of paper Section 5.2: uniaxial compression over a parameter grid, the
analogues of Figures 21-24 and the similarity check of Figures 25-26.

  micro_macro_sweep.py --out DIR [--specimen LABEL=FILE ...] [--kt 0,0.1,0.2,0.3,0.5,0.7,1.0]
                       [--nu 0.05,0.15,0.25,0.35,0.45] [--x 0.448] [--family-x 0.1,0.448,1.0]
                       [--family-nu 0.05,0.25,0.45] [--family-specimens LABEL,...]
                       [--scales 1,0.1,0.01] [--np N] [--jobs J]
                       [--strain-end 5e-4] [--velocity 0.05] [--plate-stiffness 10]
                       [--relaxation auto|W] [--template FILE] [--set key=value ...]

Specimens (--specimen LABEL=FILE, repeatable, normally two of different size dispersion): FILE is
a particle file from `ddem generate` (.h5/.hdf5/.csv, used as it is) or a packing scenario
(.yaml/.yml), which the script generates once with `ddem generate` into
DIR/specimens/LABEL-<hash>.h5 (the hash is of the scenario text, so an edited scenario is
generated again; an existing file is reused). Without --specimen, two small built-in packings are
used (cylinder D = H = 10 mm, normal radii of mean 0.8 mm with COV 0.215 and 0.174, the
dispersions of the paper's specimens 1 and 2, porosity 0.30, about 250 particles each: a
demonstration only).

Runs (one directory each, DIR/runs/LABEL/NAME), for every specimen:
  grid      k_t/k_n in --kt; rigid particles, and deformable particles with nu_p in --nu at
            k_n/(E_p rho) = --x (paper: 0.448), E_p = k_n / (x rho_mean) of the specimen.
  family    (Figures 23-24) k_t/k_n in --kt, nu_p in --family-nu, k_n/(E_p rho) in --family-x
            (--family-x '' switches it off; --family-specimens LABEL,... restricts it to
            those specimens); the rigid runs of the grid are the SDEM reference.
  similar   (Figures 25-26, first specimen only, --similarity-specimen to choose) k_t/k_n =
            --similarity-kt (0.1), nu_p = --similarity-nu (0.05), k_n/(E_p rho) = --x, with
            E_p, k_n (particles and plates) and the bond strengths scaled by each of --scales
            (paper: E_p 70/7/0.7 GPa, k_n 35/3.5/0.35 MN/m); the plate velocity is scaled by
            sqrt(scale) and the end time by 1/sqrt(scale), so the runs are similar (the time step
            scales the same way). --scales '' switches it off.
Runs that coincide (the same specimen and parameters) are run once.

Each run: the scenario template (built in, see TEMPLATE; or --template FILE with the same
{placeholders}) filled in: plates at the specimen's lowest and highest sphere extent, the top one
moving down at --velocity to the plate strain --strain-end, plate stiffness --plate-stiffness
times k_n, bonds with strengths --bond-strength (N, times the scale; "very high", so no bond
breaks, as in the paper; a run where a bond broke is reported as such), the lagged scheme with
`lagged: {relaxation: W}`: W from `ddem stability` for each deformable (specimen, x, nu_p)
(--relaxation auto, the default) or the given number. macro.csv gets about --rows rows (the time
step is read from a one-step probe per specimen). Then `ddem analyze RUN --json analysis.json`.
Each run is checked: exit status (3: ddem's instability detector), no broken bond, the
stress-strain correlation of the fit at least --min-correlation (0.99), and the plate and base
forces within --max-imbalance (5%) of each other over the second half of the record (inertia, or
a chattering lagged scheme: with stiff plates the lagged scheme can settle into a bounded
period-2 oscillation that `ddem stability` at t = 0 does not see, because the plate contacts form
later; hence the margin --relaxation-margin 0.6 on its proposal). A run failing a check gets a
status other than ok and is left out of the figures and trends.
The script is resumable: a run whose analysis.json exists (ddem finished and was analysed) is
not run again, whatever the checks said (delete the run's directory to redo it; --force redoes
all); a run that did not finish (unstable, error, interrupted) has none and is run again.

Output, in DIR:
  results.csv     one row per run: specimen, group(s), parameters, status, bonds broken, wall
                  time, and the analysis (E, E_hat, nu, correlations, Voigt, n_c, e, peak ...)
  fig21.png       E rho/(k_n n_c (1-e)) against k_t/k_n: rigid and each nu_p (at --x), Voigt
  fig22.png       nu against k_t/k_n, the same curves, Voigt (Eq. 45)
  fig23.png       E_hat against k_t/k_n for each k_n/(E_p rho) of the family, panels per nu_p
  fig24.png       nu likewise
  fig25.png       sigma_zz against the plate strain for the similarity runs
  fig26.png       sigma_zz rho/k_n against the plate strain
  summary.txt     the table and the trend checks printed at the end
All specimens are on the same figures (marker and line style per specimen).

The printed table is followed by the paper's trends, each marked HOLDS or DOES NOT HOLD:
deformable E below rigid E at every k_t/k_n (Fig. 21, 23); nu above the rigid nu for nu_p > 0.25
and below for nu_p < 0.25 (Fig. 22); E decreasing with k_n/(E_p rho) (Fig. 23). The similarity
check reports the largest relative difference of the dimensionless curves sigma_zz rho/k_n between
the scales, over the samples where the scale-1 stress is at least 10% of its peak.

Exit status: 0 when every run finished and the similarity is within --similarity-tolerance
(default 0.01); 1 when a run failed (unstable, error, bonds broken) or the similarity check
failed; 2 for bad arguments. The trends are reported, not enforced (--require-trends makes a
trend that does not hold an exit status 1 too).
"""
import argparse
import concurrent.futures
import hashlib
import json
import math
import os
import re
import sys
import threading
import time

import ddem
from ddem import (Failure, fail, fmt, main_guard, make_dir, read_macro, read_particle_file, say,
                  write_csv)
from ddem.runner import Launcher, find_program, first_error, physical_cores, time_step_of

PROG = os.path.basename(sys.argv[0])
HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT_DDEM = os.path.join(os.path.dirname(HERE), "build", "ddem")

# The run scenario. Table 3 of the paper where it makes sense: density 2780 kg/m3, k_n 35 MN/m,
# friction 0.83 (of unbonded contacts), non-viscous damping alpha 0.2; frictionless plates.
# Contact damping xi (--xi) is 0 by default: the automatic time step bounds the damped step by
# the largest element frequency times the largest damping ratio, and xi = 0.3 makes it about 50
# times smaller on the small specimens for the same E and nu (within 3%).
TEMPLATE = """\
title: micro-macro sweep {name}
scheme: {scheme}
specimen: {{file: {specimen}}}
material: {{density: {density}, kn: {kn}, kt_over_kn: {kt}, friction: {friction}, xi_n: {xi},
           xi_t: {xi}, deformable: {deformable}, E_p: {E_p}, nu_p: {nu_p},
           bond: {{enabled: true, gap_tolerance: {gap_tolerance}, normal_strength: {strength},
                  shear_strength: {strength}}}}}
damping: {{alpha_t: {alpha}, alpha_r: {alpha}}}
walls:
  - {{name: base, point: [0, 0, {z_base}], normal: [0, 0, 1], kn: {kn_plate}}}
  - {{name: plate, point: [0, 0, {z_plate}], normal: [0, 0, -1], velocity: [0, 0, {v_plate}],
     kn: {kn_plate}}}
macro: {{plate: plate, base: base, axis: z, cylinder: auto, every: {every}}}
lagged: {{relaxation: {relaxation}}}
time: {{end: {t_end}}}
output: {{directory: {out}, snapshot_every: 1000000000, progress: false}}
"""

# Built-in demonstration packings (--specimen not given): the paper's two COVs, small. Porosity
# 0.30 (n_c about 7.5): at 0.36 (n_c 6.7) the bonded network with k_t = 0 is nearly a mechanism
# and its rigid nu came out 0.45 and 0.83 instead of Voigt's 0.25 (0.250 at porosity 0.30).
DEMO_PACKING = """\
title: micro-macro sweep demonstration packing {label}
specimen:
  packing:
    cylinder: {{diameter: {d}, height: {d}}}
    radius: {{distribution: normal, mean: {mean}, cov: {cov}, min: {rmin}, max: {rmax}}}
    porosity: 0.30
    seed: {seed}
material: {{density: 2780, kn: 3.5e7, bond: {{gap_tolerance: 0.05}}}}
time: {{end: 1.0e-6}}
"""
DEMO = [("cov0.215", dict(d=0.010, mean=0.8e-3, cov=0.215, rmin=0.3e-3, rmax=1.5e-3, seed=1)),
        ("cov0.174", dict(d=0.010, mean=0.8e-3, cov=0.174, rmin=0.3e-3, rmax=1.3e-3, seed=2))]

RESULT_COLUMNS = [
    "specimen", "name", "groups", "kt_over_kn", "model", "nu_p", "x_target", "scale", "kn",
    "E_p", "relaxation", "status", "exit_code", "bonds_broken", "imbalance", "wall_seconds",
    "E", "E_hat",
    "E_correlation", "E_plate", "nu", "nu_correlation", "voigt_E", "voigt_E_hat", "voigt_nu",
    "kn_over_Ep_rho", "coordination", "porosity", "mean_radius", "particles", "contacts",
    "peak_stress", "peak_strain_plate", "range_samples", "run_dir"]

def parse_list(text, option, lo=None, hi=None, lo_open=False, allow_empty=False):
    try:
        vals = [float(t) for t in text.split(",") if t.strip()]
    except ValueError:
        fail(f"{option}: '{text}' is not a comma-separated list of numbers")
    if not vals and not allow_empty:
        fail(f"{option}: give at least one value")
    for v in vals:
        if not math.isfinite(v) or (lo is not None and (v <= lo if lo_open else v < lo)) or \
                (hi is not None and v >= hi):
            fail(f"{option}: {v:g} is out of range")
    return sorted(set(vals))


def make_launcher(args):
    """ddem on its own for --np 1, else under mpirun -n NP (oversubscribed when the runs at once
    need more ranks than there are cores)."""
    ddem_path = find_program(args.ddem, "ddem program", "--ddem")
    if args.np == 1:
        return Launcher(ddem_path)
    mpirun = find_program(args.mpirun, "MPI launcher", "--mpirun")
    return Launcher(ddem_path, mpirun, args.np,
                    oversubscribe=args.np * args.jobs > physical_cores())


# ---------------------------------------------------------------------------------------------
# Specimens


def read_specimen(path):
    """(N, mean radius, lowest z - rho, highest z + rho) of a particle file."""
    p = read_particle_file(path)
    r, z = p["radius"], p["z"]
    return len(r), float(r.mean()), float((z - r).min()), float((z + r).max())


def resolve_specimens(args, runner, out_dir):
    spec_dir = make_dir(os.path.join(out_dir, "specimens"))
    items = []
    if not args.specimen:
        for label, p in DEMO:
            path = os.path.join(spec_dir, f"{label}.yaml")
            text = DEMO_PACKING.format(label=label, **p)
            if not os.path.exists(path) or open(path).read() != text:
                with open(path, "w") as f:
                    f.write(text)
            items.append((label, path))
    else:
        for s in args.specimen:
            if "=" not in s:
                fail(f"--specimen '{s}': expected LABEL=FILE")
            label, path = s.split("=", 1)
            if not re.fullmatch(r"[A-Za-z0-9_.+-]+", label):
                fail(f"--specimen '{s}': the label may only have letters, digits and _.+-")
            if not os.path.isfile(path):
                fail(f"--specimen {label}: '{path}' does not exist")
            items.append((label, os.path.abspath(path)))
    labels = [l for l, _ in items]
    if len(set(labels)) != len(labels):
        fail("--specimen: the labels must differ")
    specs = []
    for label, path in items:
        if path.endswith((".yaml", ".yml")):
            with open(path, "rb") as f:
                h = hashlib.sha256(f.read()).hexdigest()[:12]
            h5 = os.path.join(spec_dir, f"{label}-{h}.h5")
            if not os.path.exists(h5):
                say(f"generating specimen {label} from {path} ...")
                tmp = h5 + ".tmp.h5"
                proc, wall, _ = runner.run(["generate", path, "--out", tmp, "--quiet"],
                                           parallel=False)
                if proc.returncode != 0:
                    fail(f"ddem generate {path}: {first_error(proc.stderr)}")
                os.replace(tmp, h5)
                say(f"  wrote {h5} ({wall:.1f} s)")
            path = h5
        elif not path.endswith((".h5", ".hdf5", ".csv")):
            fail(f"--specimen {label}: '{path}' is neither a particle file (.h5, .hdf5, .csv) "
                 "nor a packing scenario (.yaml)")
        n, rho, zlo, zhi = read_specimen(path)
        specs.append(dict(label=label, file=path, n=n, rho=rho, z_base=zlo, z_plate=zhi,
                          height=zhi - zlo))
    return specs


# ---------------------------------------------------------------------------------------------
# Runs


def run_name(kt, model, nu, x, scale):
    name = f"kt{kt:g}_" + ("rigid" if model == "rigid" else f"nu{nu:g}_x{x:g}")
    return name + ("" if scale == 1 else f"_s{scale:g}")


def plan_runs(args, specs):
    kts = parse_list(args.kt, "--kt", lo=0)
    nus = parse_list(args.nu, "--nu", lo=-1, hi=0.5, lo_open=True, allow_empty=True)
    x0 = args.x
    fam_x = parse_list(args.family_x, "--family-x", lo=0, lo_open=True, allow_empty=True)
    fam_nu = parse_list(args.family_nu, "--family-nu", lo=-1, hi=0.5, lo_open=True,
                        allow_empty=True)
    scales = parse_list(args.scales, "--scales", lo=0, lo_open=True, allow_empty=True)
    if scales and 1.0 not in scales:
        fail("--scales must include 1 (the reference of the similarity check)")
    sim_label = args.similarity_specimen or specs[0]["label"]
    if sim_label not in [s["label"] for s in specs]:
        fail(f"--similarity-specimen {sim_label}: no such specimen label")
    fam_labels = None
    if args.family_specimens:
        fam_labels = [t for t in args.family_specimens.split(",") if t]
        for label in fam_labels:
            if label not in [s["label"] for s in specs]:
                fail(f"--family-specimens {label}: no such specimen label")
    runs = {}

    def add(spec, group, kt, model, nu=None, x=None, scale=1.0):
        key = (spec["label"], run_name(kt, model, nu, x, scale))
        if key not in runs:
            runs[key] = dict(spec=spec, name=key[1], groups=[], kt=kt, model=model, nu=nu,
                             x=x, scale=scale)
        if group not in runs[key]["groups"]:
            runs[key]["groups"].append(group)

    for spec in specs:
        for kt in kts:
            add(spec, "grid", kt, "rigid")
            for nu in nus:
                add(spec, "grid", kt, "ddem", nu, x0)
            for nu in (fam_nu if fam_labels is None or spec["label"] in fam_labels else []):
                for x in fam_x:
                    add(spec, "family", kt, "ddem", nu, x)
        if spec["label"] == sim_label:
            for s in scales:
                add(spec, "similar", args.similarity_kt, "ddem", args.similarity_nu, x0, s)
    return list(runs.values()), dict(kts=kts, nus=nus, fam_x=fam_x, fam_nu=fam_nu,
                                     scales=scales, sim_label=sim_label)


class Study:
    def __init__(self, args, runner, out_dir):
        self.args, self.runner, self.out_dir = args, runner, out_dir
        self.relax_cache = {}
        self.relax_lock = threading.Lock()
        self.template = TEMPLATE
        if args.template:
            try:
                with open(args.template) as f:
                    self.template = f.read()
            except OSError as e:
                fail(f"--template {args.template}: {e.strerror}")
        self.user_sets = []
        for s in args.set:
            if "=" not in s:
                fail(f"--set '{s}': expected key=value")
            self.user_sets += ["--set", s]

    def scenario(self, run, run_dir, every, relaxation, t_end=None):
        a, sp = self.args, run["spec"]
        s = run["scale"]
        kn = a.kn * s
        deformable = run["model"] != "rigid"
        E_p = kn / (run["x"] * sp["rho"]) if deformable else a.kn / (0.448 * sp["rho"])
        v = a.velocity * math.sqrt(s)
        end = a.strain_end * sp["height"] / v if t_end is None else t_end
        values = dict(name=f"{sp['label']}/{run['name']}", specimen=sp["file"],
                      density=fmt(a.density), kn=fmt(kn), kt=fmt(run["kt"]),
                      friction=fmt(a.friction), xi=fmt(a.xi),
                      deformable="true" if deformable else "false", E_p=fmt(E_p),
                      nu_p=fmt(run["nu"] if deformable else 0.25),
                      gap_tolerance=fmt(a.gap_tolerance), strength=fmt(a.bond_strength * s),
                      alpha=fmt(a.alpha), z_base=fmt(sp["z_base"]), z_plate=fmt(sp["z_plate"]),
                      v_plate=fmt(-v), kn_plate=fmt(a.plate_stiffness * kn), every=every,
                      relaxation=fmt(relaxation), t_end=fmt(end), out=run_dir,
                      scheme=a.scheme if deformable else "lagged")
        try:
            text = self.template.format(**values)
        except (KeyError, IndexError, ValueError) as e:
            fail(f"the scenario template has a bad placeholder: {e}")
        return text, E_p, kn

    def write_scenario(self, path, text):
        with open(path, "w") as f:
            f.write(text)

    def probe(self, spec, kt_max):
        """The time step of the stiffest grid run (largest k_t/k_n) from a one-step run; the
        rows of macro.csv are set from it."""
        d = make_dir(os.path.join(self.out_dir, "runs", spec["label"], "probe"))
        run = dict(spec=spec, name="probe", kt=kt_max, model="rigid", nu=None, x=None,
                   scale=1.0)
        text, _, _ = self.scenario(run, d, 1, 1.0, t_end=1e-30)
        path = os.path.join(d, "scenario.yaml")
        self.write_scenario(path, text)
        proc, _, _ = self.runner.run(["run", path, "--overwrite"] + self.user_sets,
                                     parallel=False)
        if proc.returncode != 0:
            fail(f"the scenario does not run on specimen {spec['label']}: "
                 f"{first_error(proc.stderr)}")
        dt = time_step_of(proc.stdout)
        if dt is None:
            fail("cannot read the time step from ddem's output (is it the ddem program?)")
        steps = math.ceil(self.args.strain_end * spec["height"] / self.args.velocity / dt)
        every = max(1, steps // self.args.rows)
        m = re.search(r"particles (\d+) on \d+ rank.*bonds (\d+)", proc.stdout)
        spec.update(dt=dt, steps=steps, every=every,
                    bonds=int(m.group(2)) if m else None)
        return spec

    def relaxation(self, run):
        if run["model"] == "rigid" or self.args.scheme == "converged":
            return 1.0
        if self.args.relaxation != "auto":
            return float(self.args.relaxation)
        key = (run["spec"]["label"], run["x"], run["nu"])
        with self.relax_lock:
            if key in self.relax_cache:
                return self.relax_cache[key]
        d = make_dir(os.path.join(self.out_dir, "runs", run["spec"]["label"], "stability"))
        tag = f"nu{run['nu']:g}_x{run['x']:g}"
        cache = os.path.join(d, tag + ".json")
        proposed = None
        if os.path.exists(cache):
            with open(cache) as f:
                proposed = json.load(f).get("proposed")
        if proposed is None:
            probe = dict(run, scale=1.0)
            text, _, _ = self.scenario(probe, os.path.join(d, tag), 1, 1.0, t_end=1e-30)
            path = os.path.join(d, tag + ".yaml")
            self.write_scenario(path, text)
            proc, _, _ = self.runner.run(["stability", path] + self.user_sets, parallel=False)
            if proc.returncode != 0:
                fail(f"ddem stability {path}: {first_error(proc.stderr)}")
            m = re.search(r"relaxation: lagged: \{relaxation: (\S+)\}", proc.stdout)
            rho = re.search(r"rho\(B\) = (\S+)", proc.stdout)
            proposed = float(m.group(1)) if m else 1.0
            with open(cache, "w") as f:
                json.dump({"proposed": proposed, "spectral_radius": float(rho.group(1)) if rho
                           else None, "stdout": proc.stdout}, f, indent=1)
        # A margin: the proposal is the optimum for the spectrum at t = 0, without the plate
        # contacts that form under load.
        w = round(self.args.relaxation_margin * proposed, 4) if proposed < 1.0 else 1.0
        with self.relax_lock:
            self.relax_cache[key] = w
        return w

    def one(self, run):
        """Runs (unless its analysis exists) and analyses one run; returns the result row."""
        sp = run["spec"]
        run_dir = os.path.join(self.out_dir, "runs", sp["label"], run["name"])
        analysis = os.path.join(run_dir, "analysis.json")
        info_path = os.path.join(run_dir, "run_info.json")
        w = self.relaxation(run)
        text, E_p, kn = self.scenario(run, run_dir, sp["every"], w)
        row = dict(specimen=sp["label"], name=run["name"], groups="+".join(run["groups"]),
                   kt_over_kn=run["kt"], model=run["model"],
                   nu_p=run["nu"] if run["nu"] is not None else "",
                   x_target=run["x"] if run["x"] is not None else "", scale=run["scale"],
                   kn=kn, E_p=E_p if run["model"] != "rigid" else "", relaxation=w,
                   run_dir=os.path.relpath(run_dir, self.out_dir))
        skipped = os.path.exists(analysis) and os.path.exists(info_path) and not self.args.force
        tmp = analysis + ".tmp"
        if not skipped:
            make_dir(run_dir)
            for p in (analysis, info_path):
                if os.path.exists(p):
                    os.remove(p)
            path = os.path.join(run_dir, "scenario.yaml")
            self.write_scenario(path, text)
            proc, wall, _ = self.runner.run(["run", path, "--quiet", "--overwrite"] +
                                              self.user_sets)
            info = dict(exit_code=proc.returncode, wall_seconds=round(wall, 3),
                        bonds_broken="", status="")
            if proc.returncode == 0:
                try:
                    summary = ddem.Run(run_dir).summary
                except Failure:
                    summary = None
                if summary is not None and summary.bonds_broken is not None:
                    info["bonds_broken"] = summary.bonds_broken
                ap, _, _ = self.runner.run(["analyze", run_dir, "--json", tmp], parallel=False)
                info["imbalance"] = force_imbalance(run_dir)
                if ap.returncode == 0:
                    with open(tmp) as f:
                        corr = json.load(f)["E_correlation"]
                    if info["bonds_broken"] not in (0, ""):
                        info["status"] = "bonds broken"
                    elif not corr >= self.args.min_correlation:
                        info["status"] = "poor fit"
                        info["message"] = (f"stress-strain correlation {corr:.4f} < "
                                           f"{self.args.min_correlation:g}")
                    elif not info["imbalance"] <= self.args.max_imbalance:
                        info["status"] = "not quasi-static"
                        info["message"] = (f"plate and base forces differ by "
                                           f"{info['imbalance']:.3f} (relative)")
                    else:
                        info["status"] = "ok"
                else:
                    info["status"] = "analysis failed"
                    info["message"] = first_error(ap.stderr)
            else:
                info["status"] = "unstable" if proc.returncode == 3 else "failed"
                info["message"] = first_error(proc.stderr)
            with open(info_path, "w") as f:
                json.dump(info, f, indent=1)
            if os.path.exists(tmp):
                os.replace(tmp, analysis)
        with open(info_path) as f:
            info = json.load(f)
        row.update(status=info["status"], exit_code=info["exit_code"],
                   imbalance=info.get("imbalance", ""),
                   bonds_broken=info["bonds_broken"], wall_seconds=info["wall_seconds"])
        if os.path.exists(analysis):
            with open(analysis) as f:
                j = json.load(f)
            for c in RESULT_COLUMNS:
                if c in j and c not in row:  # the run's own parameters stay as planned
                    row[c] = j[c]
        with self.done_lock:
            self.done += 1
            k = self.done
        msg = f"  [{k}/{self.total}] {sp['label']}/{run['name']}: {info['status']}"
        if "E_hat" in row:
            msg += f", E_hat {row['E_hat']:.4f}, nu {row['nu']:.4f}"
        msg += " (skipped: analysis exists)" if skipped else f" ({info['wall_seconds']:.1f} s)"
        if info.get("message"):
            msg += f": {info['message']}"
        say(msg)
        return row

    def run_all(self, runs):
        self.done, self.total, self.done_lock = 0, len(runs), threading.Lock()
        rows = []
        with concurrent.futures.ThreadPoolExecutor(max_workers=self.args.jobs) as pool:
            for row in pool.map(self.one, runs):
                rows.append(row)
        return rows


# ---------------------------------------------------------------------------------------------
# Tables, trends, similarity


def force_imbalance(run_dir):
    """Mean of |F_plate - F_base| / ((F_plate + F_base)/2) over the second half of macro.csv:
    near 0 in a quasi-static test; large for inertia or a chattering (period-2) lagged scheme.
    NaN without a readable macro.csv."""
    try:
        macro = ddem.Run(run_dir).macro
    except Failure:
        return math.nan
    if macro is None:
        return math.nan
    plate, base = macro["force_plate"].tolist(), macro["force_base"].tolist()
    vals = []
    for fp, fb in list(zip(plate, base))[len(plate) // 2:]:
        a, b = abs(fp), abs(fb)
        if a + b > 0:
            vals.append(abs(a - b) / (0.5 * (a + b)))
    return sum(vals) / len(vals) if vals else math.nan


def write_results(path, rows):
    write_csv(path, RESULT_COLUMNS, [[fmt(r[c]) if isinstance(r.get(c), float) else r.get(c, "")
                                      for c in RESULT_COLUMNS] for r in rows])


def ok_rows(rows):
    return [r for r in rows if r["status"] == "ok" and "E" in r]


def find(rows, spec, kt, model, nu=None, x=None, scale=1.0):
    for r in rows:
        if (r["specimen"], r["kt_over_kn"], r["model"], r["scale"]) == (spec, kt, model, scale) \
                and (model == "rigid" or (r["nu_p"] == nu and r["x_target"] == x)):
            return r
    return None


def print_table(rows, log):
    say("", log)
    say(f"{'specimen':<12} {'run':<24} {'k_t/k_n':>7} {'nu_p':>5} {'x':>6} {'scale':>6} "
        f"{'E (Pa)':>11} {'E_hat':>7} {'Voigt':>7} {'nu':>7} {'Voigt':>7} {'r(E)':>8} "
        f"{'w':>6} {'imbal.':>7} status", log)
    for r in sorted(rows, key=lambda r: (r["specimen"], r["scale"] != 1, r["model"] != "rigid",
                                         r["x_target"] or 0, r["nu_p"] or 0, r["kt_over_kn"],
                                         -r["scale"])):
        nu_p = f"{r['nu_p']:.2f}" if r["nu_p"] != "" else "rigid"
        imb = f"{r['imbalance']:.4f}" if isinstance(r.get("imbalance"), float) else "-"
        x = f"{r['x_target']:.3f}" if r["x_target"] != "" else "-"
        if "E" in r:
            vals = (f"{r['E']:11.4e} {r['E_hat']:7.4f} {r['voigt_E_hat']:7.4f} {r['nu']:7.4f} "
                    f"{r['voigt_nu']:7.4f} {r['E_correlation']:8.5f}")
        else:
            vals = f"{'-':>11} {'-':>7} {'-':>7} {'-':>7} {'-':>7} {'-':>8}"
        say(f"{r['specimen']:<12} {r['name']:<24} {r['kt_over_kn']:7.3g} {nu_p:>5} {x:>6} "
            f"{r['scale']:6.3g} {vals} {r['relaxation']:6.3g} {imb:>7} {r['status']}", log)


def trends(rows, plan, x0, log):
    """The paper's Section 5.2 observations, checked on the results: list of (text, holds)."""
    good = ok_rows(rows)
    out = []
    specs = sorted({r["specimen"] for r in good})

    def report(text, violations, count):
        holds = count > 0 and not violations
        detail = f"{count - len(violations)} of {count} comparisons"
        if violations:
            detail += "; not at " + "; ".join(violations[:6]) + \
                      (" ..." if len(violations) > 6 else "")
        out.append((text, holds if count else None))
        say(f"  {'HOLDS' if holds else ('NOT TESTED' if count == 0 else 'DOES NOT HOLD'):<13} "
            f"{text}: {detail}", log)

    say("", log)
    say("Trends of the paper (Section 5.2):", log)
    # 1. E below rigid at every k_t/k_n (every deformable run).
    viol, n = [], 0
    for r in good:
        if r["model"] == "rigid" or r["scale"] != 1:
            continue
        rig = find(good, r["specimen"], r["kt_over_kn"], "rigid")
        if rig is None:
            continue
        n += 1
        if not r["E"] < rig["E"]:
            viol.append(f"{r['specimen']} {r['name']} ({r['E']:.4g} >= {rig['E']:.4g})")
    report("deformable E below rigid E at every k_t/k_n (Fig. 21, 23)", viol, n)
    # 2. nu above rigid for nu_p > 0.25, below for nu_p < 0.25.
    for sign, text in ((1, "nu above the rigid nu for nu_p > 0.25 (Fig. 22)"),
                       (-1, "nu below the rigid nu for nu_p < 0.25 (Fig. 22)")):
        viol, n = [], 0
        for r in good:
            if r["model"] == "rigid" or r["scale"] != 1 or \
                    not (sign * (r["nu_p"] - 0.25) > 1e-12):
                continue
            rig = find(good, r["specimen"], r["kt_over_kn"], "rigid")
            if rig is None:
                continue
            n += 1
            if not sign * (r["nu"] - rig["nu"]) > 0:
                viol.append(f"{r['specimen']} {r['name']} ({r['nu']:.4f} vs {rig['nu']:.4f})")
        report(text, viol, n)
    # 3. E decreasing with k_n/(E_p rho) at fixed k_t/k_n and nu_p.
    xs = sorted(set(plan["fam_x"]) | {x0}) if plan["fam_x"] else []
    viol, n = [], 0
    for spec in specs:
        for nu in plan["fam_nu"]:
            for kt in plan["kts"]:
                seq = [find(good, spec, kt, "ddem", nu, x) for x in xs]
                seq = [(x, r) for x, r in zip(xs, seq) if r is not None]
                for (xa, a), (xb, b) in zip(seq, seq[1:]):
                    n += 1
                    if not b["E"] < a["E"]:
                        viol.append(f"{spec} k_t/k_n {kt:g} nu_p {nu:g}: x {xa:g} -> {xb:g}")
    report("E decreasing with k_n/(E_p rho) (Fig. 23)", viol, n)
    # 4. (Fig. 24) the change of nu from the rigid nu grows with k_n/(E_p rho), nu_p != 0.25.
    viol, n = [], 0
    for spec in specs:
        for nu in plan["fam_nu"]:
            if abs(nu - 0.25) < 1e-12:
                continue
            for kt in plan["kts"]:
                rig = find(good, spec, kt, "rigid")
                if rig is None:
                    continue
                seq = [(x, find(good, spec, kt, "ddem", nu, x)) for x in xs]
                seq = [(x, r) for x, r in seq if r is not None]
                for (xa, a), (xb, b) in zip(seq, seq[1:]):
                    n += 1
                    if not abs(b["nu"] - rig["nu"]) > abs(a["nu"] - rig["nu"]):
                        viol.append(f"{spec} k_t/k_n {kt:g} nu_p {nu:g}: x {xa:g} -> {xb:g}")
    report("|nu - rigid nu| growing with k_n/(E_p rho) for nu_p != 0.25 (Fig. 24)", viol, n)
    return out


def similarity(rows, plan, out_dir, log):
    """Curves of the similarity runs and the largest relative difference of sigma rho / k_n
    from the scale-1 curve (samples with the scale-1 stress >= 10% of its peak)."""
    sim = sorted([r for r in rows if "similar" in r["groups"].split("+")],
                 key=lambda r: -r["scale"])
    curves = []
    for r in sim:
        if "E_hat" not in r:  # no analysis (the run failed): no curve
            return None, curves
        macro = read_macro(os.path.join(out_dir, r["run_dir"], "macro.csv"))
        e, s = macro["strain_plate"].tolist(), macro["stress_plate"].tolist()
        curves.append(dict(scale=r["scale"], kn=r["kn"], rho=r["mean_radius"], strain=e,
                           stress=s, dimless=[v * r["mean_radius"] / r["kn"] for v in s],
                           E_hat=r["E_hat"]))
    if len(curves) < 2:
        return None, curves
    ref = curves[0]
    peak = max(ref["dimless"])
    worst = 0.0
    for c in curves[1:]:
        for e, v in zip(ref["strain"], ref["dimless"]):
            if v < 0.1 * peak or e > c["strain"][-1] or e < c["strain"][0]:
                continue
            w = interp(c["strain"], c["dimless"], e)
            worst = max(worst, abs(w - v) / abs(v))
        c["E_hat_diff"] = abs(c["E_hat"] - ref["E_hat"]) / ref["E_hat"]
    return worst, curves


def interp(xs, ys, x):
    lo, hi = 0, len(xs) - 1
    if x <= xs[0]:
        return ys[0]
    if x >= xs[-1]:
        return ys[-1]
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if xs[mid] <= x:
            lo = mid
        else:
            hi = mid
    t = (x - xs[lo]) / (xs[hi] - xs[lo]) if xs[hi] > xs[lo] else 0.0
    return ys[lo] + t * (ys[hi] - ys[lo])


# ---------------------------------------------------------------------------------------------
# Figures

MARKERS = ["o", "s", "^", "D", "v"]
LINES = ["-", "--", ":", "-."]


def pyplot():
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        fail("matplotlib is needed for the figures")
    return plt


def voigt_curves(good, spec, kts):
    """Voigt's E_hat (Eq. 44 with Eq. 59, made dimensionless with the run's n_c, e, rho) on
    a fine k_t/k_n grid, scaled from any run of the specimen (it is c (2 + 3r)/(4 + r))."""
    r0 = next(r for r in good if r["specimen"] == spec)
    c = r0["voigt_E_hat"] * (4 + r0["kt_over_kn"]) / (2 + 3 * r0["kt_over_kn"])
    xs = [min(kts) + (max(kts) - min(kts)) * k / 100 for k in range(101)]
    return xs, [c * (2 + 3 * r) / (4 + r) for r in xs], [(1 - r) / (4 + r) for r in xs]


def curve(good, spec, kts, model, nu=None, x=None, key="E_hat"):
    pts = [(kt, find(good, spec, kt, model, nu, x)) for kt in kts]
    pts = [(kt, r[key]) for kt, r in pts if r is not None]
    return [p[0] for p in pts], [p[1] for p in pts]


def fig_grid(good, plan, x0, key, path, ylabel, title):
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 5.5))
    specs = sorted({r["specimen"] for r in good})
    colours = plt.cm.viridis([i / max(1, len(plan["nus"]) - 1) * 0.9
                              for i in range(len(plan["nus"]))])
    for si, spec in enumerate(specs):
        mk, ls = MARKERS[si % len(MARKERS)], LINES[si % len(LINES)]
        kx, ky = curve(good, spec, plan["kts"], "rigid", key=key)
        ax.plot(kx, ky, ls, marker=mk, color="black", label=f"{spec}: rigid (SDEM)")
        for ni, nu in enumerate(plan["nus"]):
            kx, ky = curve(good, spec, plan["kts"], "ddem", nu, x0, key=key)
            if kx:
                ax.plot(kx, ky, ls, marker=mk, mfc="none", color=colours[ni],
                        label=f"{spec}: DDEM $\\nu_p$ = {nu:g}")
        if key == "E_hat" or si == 0:  # Voigt's nu (Eq. 45) is the same for every specimen
            vx, ve, vn = voigt_curves(good, spec, plan["kts"])
            ax.plot(vx, ve if key == "E_hat" else vn, ls, color="tab:red", lw=1,
                    label=(f"{spec}: Voigt (Eq. 44, 59)" if key == "E_hat"
                           else "Voigt (Eq. 45)"))
    ax.set_xlabel(r"$k_t/k_n$")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fig_family(good, plan, x0, key, path, ylabel, title):
    plt = pyplot()
    nus = plan["fam_nu"]
    xs = sorted(set(plan["fam_x"]) | {x0})
    fig, axes = plt.subplots(1, len(nus), figsize=(4.6 * len(nus), 4.6), squeeze=False)
    specs = sorted({r["specimen"] for r in good})
    colours = plt.cm.plasma([i / max(1, len(xs) - 1) * 0.85 for i in range(len(xs))])
    for pi, (ax, nu) in enumerate(zip(axes[0], nus)):
        for si, spec in enumerate(specs):
            mk, ls = MARKERS[si % len(MARKERS)], LINES[si % len(LINES)]
            kx, ky = curve(good, spec, plan["kts"], "rigid", key=key)
            ax.plot(kx, ky, ls, marker=mk, color="black", label=f"{spec}: rigid")
            for xi, x in enumerate(xs):
                kx, ky = curve(good, spec, plan["kts"], "ddem", nu, x, key=key)
                if kx:
                    ax.plot(kx, ky, ls, marker=mk, mfc="none", color=colours[xi],
                            label=f"{spec}: $k_n/(E_p\\bar\\rho)$ = {x:g}")
            if si == 0:
                vx, ve, vn = voigt_curves(good, spec, plan["kts"])
                ax.plot(vx, ve if key == "E_hat" else vn, "-", color="tab:red", lw=1,
                        label=f"{spec}: Voigt")
        ax.set_title(f"({'ABCDEFGH'[pi % 8]}) $\\nu_p$ = {nu:g}", fontsize=10)
        ax.set_xlabel(r"$k_t/k_n$")
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    axes[0][0].legend(fontsize=6.5)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fig_similarity(curves, spec, path25, path26, worst):
    plt = pyplot()
    for path, key, ylabel, scale in (
            (path25, "stress", r"$\sigma_{zz}$ (MPa)", 1e-6),
            (path26, "dimless", r"$\sigma_{zz}\,\bar\rho/k_n$", 1.0)):
        fig, ax = plt.subplots(figsize=(6.5, 5))
        for i, c in enumerate(curves):
            ax.plot([e * 1e3 for e in c["strain"]], [v * scale for v in c[key]],
                    LINES[i % len(LINES)], lw=2.2 - 0.5 * i,
                    label=f"scale {c['scale']:g}: $k_n$ = {c['kn'] / 1e6:g} MN/m")
        ax.set_xlabel(r"plate strain $\varepsilon_{zz}$ ($10^{-3}$)")
        ax.set_ylabel(ylabel)
        t = f"{spec}: similarity (Fig. {'25' if key == 'stress' else '26'})"
        if key == "dimless" and worst is not None:
            t += f", max relative difference {worst:.2e}"
        ax.set_title(t, fontsize=10)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)


# ---------------------------------------------------------------------------------------------


def main():
    p = argparse.ArgumentParser(
        prog=PROG, description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="See the module docstring (head -70 " + os.path.abspath(__file__) + ") and "
               "README section 'Micro-macro sweep'.")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--specimen", action="append", default=[], metavar="LABEL=FILE",
                   help="specimen: particle file (.h5/.csv) or packing scenario (.yaml); "
                        "repeatable (default: two small built-in packings)")
    p.add_argument("--kt", default="0,0.1,0.2,0.3,0.5,0.7,1.0", help="k_t/k_n values")
    p.add_argument("--nu", default="0.05,0.15,0.25,0.35,0.45",
                   help="nu_p of the grid at --x ('' for rigid only)")
    p.add_argument("--x", type=float, default=0.448, help="k_n/(E_p rho_mean) of the grid")
    p.add_argument("--family-x", default="0.1,0.448,1.0",
                   help="k_n/(E_p rho_mean) of the Fig. 23/24 family ('' for none)")
    p.add_argument("--family-nu", default="0.05,0.25,0.45", help="nu_p of the family panels")
    p.add_argument("--family-specimens", default="",
                   help="comma-separated labels that get the family (default: every specimen; "
                        "the paper ran it on specimen 1 only)")
    p.add_argument("--scales", default="1,0.1,0.01",
                   help="similarity scales of E_p, k_n, strengths ('' for none)")
    p.add_argument("--similarity-specimen", help="label (default: the first specimen)")
    p.add_argument("--similarity-kt", type=float, default=0.1)
    p.add_argument("--similarity-nu", type=float, default=0.05)
    p.add_argument("--similarity-tolerance", type=float, default=0.01,
                   help="largest relative difference of sigma rho/k_n allowed (default 0.01)")
    p.add_argument("--np", type=int, default=1, help="MPI ranks per run (default 1)")
    p.add_argument("--jobs", type=int, default=1, help="runs at once (default 1)")
    p.add_argument("--kn", type=float, default=3.5e7, help="k_n at scale 1 (N/m, Table 3)")
    p.add_argument("--density", type=float, default=2780.0)
    p.add_argument("--friction", type=float, default=0.83)
    p.add_argument("--alpha", type=float, default=0.2, help="non-viscous damping alpha_t, r")
    p.add_argument("--xi", type=float, default=0.0, help="contact damping xi_n = xi_t")
    p.add_argument("--plate-stiffness", type=float, default=10.0,
                   help="particle-plate k_n as a multiple of k_n (default 10)")
    p.add_argument("--bond-strength", type=float, default=1.8e8,
                   help="phi_n = phi_t at scale 1 (N, default 1.8e8: 1e6 x Table 3, no breakage)")
    p.add_argument("--gap-tolerance", type=float, default=0.05, help="bond.gap_tolerance")
    p.add_argument("--velocity", type=float, default=0.05, help="plate speed at scale 1 (m/s)")
    p.add_argument("--strain-end", type=float, default=5e-4, help="final plate strain")
    p.add_argument("--rows", type=int, default=200, help="about this many macro.csv rows")
    p.add_argument("--relaxation", default="auto",
                   help="lagged.relaxation of deformable runs: auto (ddem stability) or W")
    p.add_argument("--relaxation-margin", type=float, default=0.6,
                   help="with auto: the proposed W (when < 1) times this (default 0.6: the "
                        "proposal, made at t = 0, misses the plate contacts that form later)")
    p.add_argument("--scheme", choices=["lagged", "converged"], default="lagged",
                   help="DDEM scheme of the deformable runs (converged: about 5 times slower)")
    p.add_argument("--min-correlation", type=float, default=0.99,
                   help="a run whose stress-strain correlation is lower is 'poor fit' (failed)")
    p.add_argument("--max-imbalance", type=float, default=0.05,
                   help="a run whose plate and base forces differ by more (relative, mean over "
                        "the second half of the record) is 'not quasi-static' (failed)")
    p.add_argument("--template", help="scenario template file with the {placeholders} of "
                                      "the built-in one")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="scenario override for every run (repeatable)")
    p.add_argument("--force", action="store_true", help="rerun runs whose analysis exists")
    p.add_argument("--require-trends", action="store_true",
                   help="exit 1 when a trend of the paper does not hold")
    p.add_argument("--ddem", default=os.environ.get("DDEM", DEFAULT_DDEM),
                   help="ddem program (default $DDEM or %(default)s)")
    p.add_argument("--mpirun", default="mpirun", help="MPI launcher (default mpirun)")
    args = p.parse_args()
    return study(args)


def study(args):
    if args.np < 1 or args.jobs < 1:
        fail("--np and --jobs must be at least 1")
    for name in ("x", "kn", "density", "velocity", "strain_end", "plate_stiffness",
                 "bond_strength", "similarity_tolerance"):
        v = getattr(args, name)
        if not (math.isfinite(v) and v > 0):
            fail(f"--{name.replace('_', '-')} must be positive")
    if args.rows < 2:
        fail("--rows must be at least 2")
    if args.relaxation != "auto":
        try:
            w = float(args.relaxation)
        except ValueError:
            fail("--relaxation: auto or a number in (0, 1]")
        if not 0 < w <= 1:
            fail("--relaxation: auto or a number in (0, 1]")
    out_dir = os.path.abspath(make_dir(args.out))
    runner = make_launcher(args)
    specs = resolve_specimens(args, runner, out_dir)
    runs, plan = plan_runs(args, specs)
    st = Study(args, runner, out_dir)
    log = []
    t0 = time.monotonic()
    for spec in specs:
        st.probe(spec, max(plan["kts"] + [args.similarity_kt]))
        say(f"specimen {spec['label']}: {spec['file']}\n  {spec['n']} particles, {spec['bonds']} "
            f"bonds, mean radius {spec['rho']:.6g} m, H {spec['height']:.6g} m; dt "
            f"{spec['dt']:.4g} s (k_t/k_n {max(plan['kts']):g}), {spec['steps']} steps to "
            f"plate strain {args.strain_end:g} at {args.velocity:g} m/s, macro row every "
            f"{spec['every']} steps", log)
    say(f"{len(runs)} runs, {args.np} rank(s) each, {args.jobs} at once", log)
    rows = st.run_all(runs)
    wall = time.monotonic() - t0
    csv_path = os.path.join(out_dir, "results.csv")
    write_results(csv_path, rows)
    print_table(rows, log)
    failed = [r for r in rows if r["status"] != "ok"]
    if failed:
        say(f"\n{len(failed)} run(s) did not finish cleanly: " +
            ", ".join(f"{r['specimen']}/{r['name']} ({r['status']})" for r in failed), log)
    tr = trends(rows, plan, args.x, log)
    good = ok_rows(rows)
    figures = []
    if good:
        f21, f22 = os.path.join(out_dir, "fig21.png"), os.path.join(out_dir, "fig22.png")
        fig_grid(good, plan, args.x, "E_hat", f21, r"$E\,\bar\rho\,/\,(k_n\,n_c\,(1-e))$",
                 f"Fig. 21 analogue: $k_n/(E_p\\bar\\rho)$ = {args.x:g}")
        fig_grid(good, plan, args.x, "nu", f22, r"$\nu$",
                 f"Fig. 22 analogue: $k_n/(E_p\\bar\\rho)$ = {args.x:g}")
        figures += [f21, f22]
        if plan["fam_x"] and plan["fam_nu"]:
            f23, f24 = os.path.join(out_dir, "fig23.png"), os.path.join(out_dir, "fig24.png")
            fig_family(good, plan, args.x, "E_hat", f23, r"$E\,\bar\rho\,/\,(k_n\,n_c\,(1-e))$",
                       "Fig. 23 analogue")
            fig_family(good, plan, args.x, "nu", f24, r"$\nu$", "Fig. 24 analogue")
            figures += [f23, f24]
    sim_ok = True
    if plan["scales"]:
        worst, curves = similarity(rows, plan, out_dir, log)
        say("", log)
        if worst is None:
            say("Similarity (Fig. 25-26): NOT AVAILABLE (a similarity run failed)", log)
            sim_ok = False
        else:
            f25, f26 = os.path.join(out_dir, "fig25.png"), os.path.join(out_dir, "fig26.png")
            fig_similarity(curves, plan["sim_label"], f25, f26, worst)
            figures += [f25, f26]
            sim_bad = [r for r in rows if "similar" in r["groups"].split("+")
                       and r["status"] != "ok"]
            sim_ok = worst <= args.similarity_tolerance and not sim_bad
            if sim_bad:
                say("Similarity runs that failed a check (their curves are still compared): " +
                    ", ".join(f"{r['name']} ({r['status']})" for r in sim_bad), log)
            scales_text = ", ".join(f"{c['scale']:g}" for c in curves)
            say(f"Similarity (Fig. 25-26), {plan['sim_label']}, scales "
                f"{scales_text}: largest relative difference "
                f"of sigma_zz rho/k_n {worst:.3e} (tolerance {args.similarity_tolerance:g}): "
                f"{'WITHIN' if sim_ok else 'ABOVE'} tolerance; E_hat differs by " +
                ", ".join(f"{c['E_hat_diff']:.2e}" for c in curves[1:]), log)
    say("", log)
    say(f"wrote {csv_path}", log)
    for f in figures:
        say(f"wrote {f}", log)
    say(f"total {wall:.1f} s", log)
    with open(os.path.join(out_dir, "summary.txt"), "w") as f:
        f.write("\n".join(log) + "\n")
    code = 0
    if failed or not sim_ok:
        code = 1
    if args.require_trends and any(h is False for _, h in tr):
        code = 1
    return code


if __name__ == "__main__":
    main_guard(main)
