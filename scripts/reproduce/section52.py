"""Paper Section 5.2, Figures 21-26: the micro-macro study on the full-size dense specimens.

Full mode: the two Table 2 specimens (generated here as in the table2 section, at the paper's
porosity, cached in ctx.out/specimens/), then scripts/micro_macro_sweep.py three times:
  main        both specimens, k_t/k_n 0, 0.1, 0.2, 0.3, 0.5, 0.7, 1; rigid and nu_p 0.05, 0.15,
              0.25, 0.35, 0.45 at k_n/(E_p rho) = 0.448 (E_p 7e10 for specimen 1, 9.47e10 for
              specimen 2: Figs. 21-22), and the family k_n/(E_p rho) = 0.313 (E_p = 1e11) at
              nu_p 0.05, 0.25, 0.45 on specimen 1 only, as in the paper (Figs. 23-24). Bonds
              "very high" (the sweep's default strength): no bond breaks in the elastic range.
  similarity  specimen 1, k_t/k_n 0.1, nu_p 0.05, E_p 70/7/0.7 GPa with k_n 35/3.5/0.35 MN/m and
              the bond strength 180/18/1.8 N, as in the paper (Figs. 25-26).
  fig19       specimen 2, k_t/k_n 0.4, nu_p 0.45 (and its rigid run): the initial loading of
              Figs. 19-20, its linear correlation, the two stresses of Eq. 55 and 42, nu settling.
  packings    rigid runs at every k_t/k_n of the main grid on packings of both specimens from
              other seeds (specimen 1: seeds 1-4, specimen 2: seeds 2-4; the same statistics):
              the scatter of SDEM against Voigt between packings, with E from Bagi's strain
              (Eq. 43, the paper's) and from the plates' travel (Eq. 57); and each packing's
              affine (Voigt) bound evaluated on its own bonds (affine.py), which the plates' E
              must stay below, against Voigt's statistical formula.
Each sweep is resumable (a finished run is never redone) and works in a directory named after
the specimens' content, so a changed packing starts a fresh sweep instead of mixing runs.
The failure runs of Figs. 14-18 are the failure section's (failure.py).

--quick: the sweep's two small built-in specimens (about 250 particles, D = H = 10 mm) on a small
grid (k_t/k_n 0, 0.5; nu_p 0.05, 0.45; family k_n/(E_p rho) 1; scales 1, 0.1), with the paper's
trends and the similarity as checks.
"""
import csv
import hashlib

from ddem import Run

from .common import Check, file_hash, packing_code_hash, pyplot, write_json
from . import table2

NAME = "section52"
TITLE = "Section 5.2, Figures 21-26: micro-macro relations on specimens 1 and 2"
ORDER = 50

PAPER_X, FAMILY_X = 0.448, 0.313  # k_n/(E_p rho): E_p 7e10 (9.47e10 for s2), 1e11 (s1)
KT = "0,0.1,0.2,0.3,0.5,0.7,1.0"
NU = "0.05,0.15,0.25,0.35,0.45"
SIMILARITY_STRENGTH = 180.0  # N at scale 1 (Table 3); 18 and 1.8 N at the scales 0.1, 0.01


def data_hash(path):
    """sha256 of a particle file's positions and radii (not of its bytes: the HDF5 file carries
    provenance with times, which differ between two generations of the same packing)."""
    import h5py
    import numpy as np
    h = hashlib.sha256()
    with h5py.File(path, "r") as f:
        for name in ("position", "radius"):
            h.update(np.ascontiguousarray(f[name][...], dtype="<f8").tobytes())
    return h.hexdigest()[:16]


# Other seeds of each specimen's packing scenario (its own seed comes first in the sweep).
OTHER_SEEDS = {"specimen1": (2, 3, 4), "specimen2": (3, 4)}
# SDEM against Voigt with E from the plates' travel, k_t/k_n >= 0.1 ("agree very well").
VOIGT_TOLERANCE = 0.05
SWEEP_GAP_TOLERANCE = 0.05  # micro_macro_sweep.py's default --gap-tolerance, which the sweeps use


def one_specimen(ctx, label, name, extra_sets=()):
    """ctx.out/specimens/<name>.h5 from the scenario of Table 2's `label`, generated once (keyed
    on the scenario, the overrides and the packing code, not on the binary: a rebuild that
    leaves the generator alone keeps it and the sweeps). Returns (path, data hash)."""
    scenario = ctx.repo / "examples" / "specimens" / table2.SCENARIOS[label]
    sets = [f"specimen.packing.porosity={table2.PAPER[label]['e']}", *extra_sets]
    inputs = {"scenario": file_hash(scenario), "sets": sets,
              "packing_code": packing_code_hash(ctx.repo)}
    path = ctx.out / "specimens" / f"{name}.h5"

    def work():
        seconds = table2.generate(ctx, name, scenario, sets)
        return {"seconds": seconds, "hash": data_hash(path)}

    got = ctx.cached(f"specimen_{name}", inputs, work, binary_sensitive=False)
    if not path.exists() or data_hash(path) != got["hash"]:
        (ctx.out / "cache" / f"specimen_{name}.json").unlink()
        got = ctx.cached(f"specimen_{name}", inputs, work, binary_sensitive=False)
    return path, got["hash"]


def specimen_files(ctx):
    """The two Table 2 specimens, generated once."""
    return {short: one_specimen(ctx, label, label)
            for label, short in (("specimen1", "s1"), ("specimen2", "s2"))}


def seed_files(ctx, files):
    """label -> [(short name, path, hash)]: each specimen's own packing and OTHER_SEEDS."""
    out = {}
    for label, short in (("specimen1", "s1"), ("specimen2", "s2")):
        out[label] = [(f"{short}_own", *files[short])]
        for seed in OTHER_SEEDS[label]:
            name = f"{label}_seed{seed}"
            out[label].append((f"{short}_seed{seed}",
                               *one_specimen(ctx, label, name, [f"specimen.packing.seed={seed}"])))
    return out


def packing_scatter(rows):
    """Per specimen family ('s1', 's2') and k_t/k_n: E_hat against Voigt's, with E from Bagi's
    strain and from the plates' travel (E_plate), for every packing; nu against Voigt's."""
    import statistics
    out = {}
    for r in rows:
        if r["status"] != "ok" or r["model"] != "rigid":
            continue
        family = r["specimen"].split("_")[0]
        kt = f"{float(r['kt_over_kn']):g}"
        e_hat, voigt = float(r["E_hat"]), float(r["voigt_E_hat"])
        e_plate_hat = e_hat * float(r["E_plate"]) / float(r["E"])
        cell = out.setdefault(family, {}).setdefault(kt, {"packings": {}})
        cell["packings"][r["specimen"]] = {
            "E_hat_bagi": e_hat, "E_hat_plates": e_plate_hat, "voigt_E_hat": voigt,
            "error_bagi": e_hat / voigt - 1, "error_plates": e_plate_hat / voigt - 1,
            "nu": float(r["nu"]), "voigt_nu": float(r["voigt_nu"]),
            "n_c": float(r["coordination"]), "e": float(r["porosity"]),
            "particles": int(float(r["particles"]))}
    for family in out.values():
        for cell in family.values():
            p = cell["packings"].values()
            for key in ("error_bagi", "error_plates"):
                values = [v[key] for v in p]
                cell[key + "_mean"] = statistics.mean(values)
                cell[key + "_sd"] = statistics.stdev(values) if len(values) > 1 else 0.0
    return out


def affine_bounds(ctx, seeds, rows):
    """Per family and k_t/k_n: each packing's affine (Voigt) stiffness evaluated on its own bonds
    (affine.py) against Voigt's statistical formula and against the measured E (plates and
    Bagi). Minimum potential energy bounds the specimen's true E by the affine one."""
    import statistics
    import h5py
    from . import affine
    paths = {short: path for entries in seeds.values() for short, path, _ in entries}
    branches = {}
    out = {}
    for r in rows:
        if r["status"] != "ok" or r["model"] != "rigid":
            continue
        short = r["specimen"]
        if short not in branches:
            with h5py.File(paths[short], "r") as f:
                x, radius = f["position"][...], f["radius"][...]
            # The sweep's bond rule (micro_macro_sweep.py --gap-tolerance, not given here).
            pairs = affine.bonded_pairs(x, radius, SWEEP_GAP_TOLERANCE)
            if len(pairs) != int(float(r["contacts"])):
                raise RuntimeError(f"{short}: {len(pairs)} bonds within the gap tolerance "
                                   f"{SWEEP_GAP_TOLERANCE}, {r['contacts']} in its run")
            branches[short] = x[pairs[:, 1]] - x[pairs[:, 0]]
        kn = float(r["kn"])
        c = affine.affine_stiffness(branches[short], kn, float(r["kt_over_kn"]) * kn,
                                    cylinder_volume(ctx, short))
        e_aff, nu_aff = affine.axial_constants(c)
        family = short.split("_")[0]
        cell = out.setdefault(family, {}).setdefault(f"{float(r['kt_over_kn']):g}",
                                                     {"packings": {}})
        cell["packings"][short] = {
            "E_affine": e_aff, "nu_affine": nu_aff, "E_plates": float(r["E_plate"]),
            "E_bagi": float(r["E"]), "voigt_E": float(r["voigt_E"]),
            "affine_vs_voigt": e_aff / float(r["voigt_E"]) - 1,
            "plates_vs_affine": float(r["E_plate"]) / e_aff - 1,
            "bagi_vs_affine": float(r["E"]) / e_aff - 1}
    for family in out.values():
        for cell in family.values():
            for key in ("affine_vs_voigt", "plates_vs_affine", "bagi_vs_affine"):
                cell[key + "_mean"] = statistics.mean(v[key] for v in cell["packings"].values())
    return out


def cylinder_volume(ctx, short):
    """The specimen cylinder's volume (m^3) from its Table 2 scenario."""
    import math
    import yaml
    label = "specimen1" if short.startswith("s1") else "specimen2"
    spec = yaml.safe_load((ctx.repo / "examples" / "specimens" / table2.SCENARIOS[label])
                          .read_text())["specimen"]["packing"]["cylinder"]
    return math.pi * spec["diameter"] ** 2 / 4 * spec["height"]


def affine_checks(bounds):
    checks = []
    for family, per_kt in sorted(bounds.items()):
        above = [f"{name} k_t/k_n {kt}: {v['plates_vs_affine']:+.2%}"
                 for kt, cell in per_kt.items() for name, v in cell["packings"].items()
                 if v["plates_vs_affine"] > 0]
        checks.append(Check(f"packings {family}: E from the plates at most the affine bound of "
                            "each packing's own bonds (minimum potential energy)", not above,
                            "every packing and k_t/k_n below it" if not above else
                            "above: " + ", ".join(above)))
        shortfall = {kt: -cell["plates_vs_affine_mean"] for kt, cell in per_kt.items()}
        kts = sorted(shortfall, key=float)
        checks.append(Check(f"packings {family}: the non-affine relaxation is largest at k_t = 0",
                            shortfall[kts[0]] == max(shortfall.values()),
                            ", ".join(f"k_t/k_n {kt}: {-shortfall[kt]:+.2%}" for kt in kts)))
    return checks


def scatter_checks(scatter):
    checks = []
    for family, per_kt in sorted(scatter.items()):
        worst = max((abs(v["error_plates"]), kt, name) for kt, cell in per_kt.items()
                    if float(kt) >= 0.1 for name, v in cell["packings"].items())
        checks.append(Check(
            f"packings {family}: SDEM with E from the plates within {VOIGT_TOLERANCE:.0%} of "
            "Voigt for k_t/k_n >= 0.1 on every packing (the paper: 'agree very well')",
            worst[0] <= VOIGT_TOLERANCE,
            f"largest |error| {worst[0]:.2%} ({worst[2]}, k_t/k_n {worst[1]})"))
        tighter = [kt for kt, cell in per_kt.items()
                   if cell["error_plates_sd"] < cell["error_bagi_sd"]]
        checks.append(Check(
            f"packings {family}: between packings, E from the plates scatters less than E from "
            "Bagi's strain at every k_t/k_n", len(tighter) == len(per_kt),
            ", ".join(f"k_t/k_n {kt}: SD {cell['error_plates_sd']:.2%} against "
                      f"{cell['error_bagi_sd']:.2%}" for kt, cell in sorted(per_kt.items()))))
    return checks


def read_rows(sweep_dir):
    with open(sweep_dir / "results.csv") as f:
        return list(csv.DictReader(f))


def sweep_checks(tag, sweep_dir):
    """The sweep's own verdicts as checks: every run ok, each trend line, the similarity."""
    checks = []
    rows = read_rows(sweep_dir)
    bad = [f"{r['specimen']}/{r['name']} ({r['status']})" for r in rows if r["status"] != "ok"]
    checks.append(Check(f"{tag}: every run finished cleanly (no instability, no broken bond, "
                        "fit correlation >= 0.99, plate/base forces within 5%)", not bad,
                        f"{len(rows) - len(bad)} of {len(rows)} ok" +
                        (": not " + ", ".join(bad[:8]) if bad else "")))
    for line in (sweep_dir / "summary.txt").read_text().splitlines():
        s = line.strip()
        if s.startswith("HOLDS") or s.startswith("DOES NOT HOLD"):
            text = s[len("HOLDS"):] if s.startswith("HOLDS") else s[len("DOES NOT HOLD"):]
            what, _, detail = text.strip().partition(": ")
            checks.append(Check(f"{tag}: trend {what}", s.startswith("HOLDS"), detail))
        elif s.startswith("Similarity (Fig. 25-26)"):
            checks.append(Check(f"{tag}: similarity of sigma_zz rho/k_n (Figs. 25-26)",
                                "WITHIN" in s, s))
    return checks, rows


def summarise(rows):
    """Per specimen and k_t/k_n: E_hat and nu rigid / per nu_p / Voigt (the Fig. 21-24 data)."""
    out = {}
    for r in rows:
        if r["status"] != "ok":
            continue
        spec = out.setdefault(r["specimen"], {})
        kt = spec.setdefault(f"{float(r['kt_over_kn']):g}", {})
        if r["model"] == "rigid":
            key = "rigid"
        else:
            key = f"ddem nu_p={float(r['nu_p']):g} x={float(r['x_target']):g}" + \
                  (f" scale={float(r['scale']):g}" if float(r["scale"]) != 1 else "")
        kt[key] = {"E_hat": float(r["E_hat"]), "nu": float(r["nu"]), "E": float(r["E"])}
        kt["voigt"] = {"E_hat": float(r["voigt_E_hat"]), "nu": float(r["voigt_nu"])}
        spec["n_c"], spec["e"] = float(r["coordination"]), float(r["porosity"])
    return out


PAPER_FIG19_CORRELATION = 0.999677  # the paper's linear correlation of its Fig. 19 data
NU_SETTLED = 0.005  # Fig. 20: nu over the last third of the fit range within this of its end value


def fig19_20(ctx, rows, out_dir):
    """Figs. 19-20: specimen 2, DDEM, nu_p 0.45, k_t/k_n 0.4: the stress-strain curve of the
    initial loading and its linear correlation, the two stresses (F/A, Eq. 55; the average,
    Eq. 42) against each other, and the evolution of nu (Bagi, Eq. 56-58) to a settled value."""
    run = next(r for r in rows if r["model"] == "ddem" and r["status"] == "ok")
    table = Run(out_dir / run["run_dir"]).macro
    if table is None:
        raise RuntimeError(f"{out_dir / run['run_dir']}: no macro.csv")
    macro = table.rows()
    # The fit's range, as `ddem analyze` selects it: the rows up to the peak plate stress with
    # stress_plate within 10-50% of that peak.
    ipk = max(range(len(macro)), key=lambda k: macro[k]["stress_plate"])
    peak = macro[ipk]["stress_plate"]
    fit = [r for r in macro[:ipk + 1] if 0.1 * peak <= r["stress_plate"] <= 0.5 * peak]
    if len(fit) != int(float(run["range_samples"])):
        raise RuntimeError(f"Fig. 19: {len(fit)} samples in the fit range, the sweep's analysis "
                           f"had {run['range_samples']}")
    nu_end = fit[-1]["poisson"]
    last = fit[len(fit) * 2 // 3:]
    nu_spread = max(abs(r["poisson"] - nu_end) for r in last)
    # F/A carries the plate's contact oscillations, the average over the particles does not:
    # their mean difference over the range, and the largest one.
    stress_diff = sum(r["stress_rel_diff"] for r in fit) / len(fit)
    stress_diff_max = max(abs(r["stress_rel_diff"]) for r in fit)
    out = {"E": float(run["E"]), "E_correlation": float(run["E_correlation"]),
           "nu": float(run["nu"]), "nu_end_of_range": nu_end, "nu_spread_last_third": nu_spread,
           "average_vs_plate_stress_mean_rel_diff": stress_diff,
           "average_vs_plate_stress_max_rel_diff": stress_diff_max,
           "paper_correlation": PAPER_FIG19_CORRELATION, "run_dir": run["run_dir"],
           "strain_range": [fit[0]["strain_axial"], fit[-1]["strain_axial"]]}
    checks = [
        Check("Fig. 19: specimen 2 (DDEM, nu_p 0.45, k_t/k_n 0.4) linear in its fit range "
              f"(correlation >= 0.999; the paper's {PAPER_FIG19_CORRELATION})",
              out["E_correlation"] >= 0.999,
              f"correlation {out['E_correlation']:.6f}, E {out['E'] / 1e9:.2f} GPa over "
              f"{len(fit)} samples"),
        Check(f"Fig. 20: nu settles (within {NU_SETTLED} of its end value over the last third of "
              "the fit range)", nu_spread <= NU_SETTLED,
              f"nu {nu_end:.4f} at the end, spread {nu_spread:.4f}"),
        Check("Eq. 55 against Eq. 42: the average stress and the plate stress F/A agree within "
              "5% on the mean over the fit range", abs(stress_diff) <= 0.05,
              f"mean relative difference {stress_diff:+.4f}, largest {stress_diff_max:.4f} (F/A "
              "oscillates with the plate contacts)")]
    figure(ctx, macro, fit, out)
    return checks, out


def figure(ctx, macro, fit, out):
    plt = pyplot(ctx, "Fig. 19-20 figure")
    if plt is None:
        return
    fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.8))
    a.plot([abs(r["strain_axial"]) for r in macro], [r["stress_plate"] / 1e6 for r in macro],
           "b-", label="F / A (Eq. 55)")
    a.plot([abs(r["strain_axial"]) for r in macro], [r["stress_avg"] / 1e6 for r in macro], "g--",
           label="average stress (Eq. 42)")
    a.axvspan(abs(fit[0]["strain_axial"]), abs(fit[-1]["strain_axial"]), color="0.9",
              label=f"fit range, correlation {out['E_correlation']:.6f}")
    a.set_xlabel(r"axial strain $|\varepsilon_{zz}|$ (Bagi, Eq. 58)")
    a.set_ylabel("axial stress (MPa, compression)")
    a.legend(fontsize=7)
    a.set_title("Fig. 19: specimen 2, DDEM, $\\nu_p$ 0.45, $k_t/k_n$ 0.4", fontsize=9)
    b.plot([1e3 * r["time"] for r in macro], [r["poisson"] for r in macro], "k-")
    b.axvspan(1e3 * fit[0]["time"], 1e3 * fit[-1]["time"], color="0.9")
    b.set_xlabel("time (ms)")
    b.set_ylabel(r"$\nu = -\varepsilon_r / \varepsilon_a$ (Eq. 56, 58)")
    b.set_ylim(0, 0.5)
    b.set_title(f"Fig. 20: nu settles at {out['nu_end_of_range']:.4f}", fontsize=9)
    fig.tight_layout()
    path = ctx.figures / "section52_fig19_20.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    ctx.log(f"wrote {path}")


def run_sweep(ctx, tag, sweep_dir, args):
    ctx.log(f"{tag}: scripts/micro_macro_sweep.py --out {sweep_dir} (resumes finished runs)")
    proc = ctx.script("micro_macro_sweep.py", "--out", sweep_dir, "--np", ctx.np, "--jobs",
                      ctx.jobs, *args, check=False)
    if not (sweep_dir / "summary.txt").exists():
        raise RuntimeError(f"micro_macro_sweep.py ({tag}) exit {proc.returncode} without a "
                           f"summary; see {ctx.out / 'micro_macro_sweep.log'}")
    checks, rows = sweep_checks(tag, sweep_dir)
    return checks, rows


def run(ctx):
    results = {}
    checks = []
    if ctx.quick:
        sweep_dir = ctx.out / "sweep_quick"
        c, rows = run_sweep(ctx, "quick", sweep_dir,
                            ["--kt", "0,0.5", "--nu", "0.05,0.45", "--family-x", "1.0",
                             "--family-nu", "0.05,0.45", "--scales", "1,0.1"])
        checks += c
        results["quick"] = {"summary": summarise(rows),
                            "command": "scripts/micro_macro_sweep.py --out DIR --kt 0,0.5 --nu "
                                       "0.05,0.45 --family-x 1.0 --family-nu 0.05,0.45 "
                                       "--scales 1,0.1"}
        write_json(ctx.out / "results.json", results)
        return checks
    files = specimen_files(ctx)
    tag_hash = hashlib.sha256("".join(h for _, h in files.values()).encode()).hexdigest()[:10]
    spec_args = []
    for short, (path, _) in files.items():
        spec_args += ["--specimen", f"{short}={path}"]
    main_dir = ctx.out / f"sweep-main-{tag_hash}"
    main_args = spec_args + ["--kt", KT, "--nu", NU, "--x", str(PAPER_X),
                             "--family-x", str(FAMILY_X), "--family-nu", "0.05,0.25,0.45",
                             "--family-specimens", "s1", "--scales", ""]
    c, rows = run_sweep(ctx, "main", main_dir, main_args)
    checks += c
    results["main"] = {"summary": summarise(rows), "dir": str(main_dir),
                       "command": "scripts/micro_macro_sweep.py --out DIR " +
                                  " ".join(main_args)}
    sim_dir = ctx.out / f"sweep-similarity-{tag_hash}"
    sim_args = ["--specimen", f"s1={files['s1'][0]}", "--kt", "0.1", "--nu", "",
                "--family-x", "", "--scales", "1,0.1,0.01", "--bond-strength",
                str(SIMILARITY_STRENGTH)]
    c, rows = run_sweep(ctx, "similarity", sim_dir, sim_args)
    checks += c
    results["similarity"] = {"summary": summarise(rows), "dir": str(sim_dir),
                             "command": "scripts/micro_macro_sweep.py --out DIR " +
                                        " ".join(sim_args)}
    # Figs. 19-20: the initial loading of specimen 2 at nu_p 0.45, k_t/k_n 0.4.
    f19_dir = ctx.out / f"sweep-fig19-{tag_hash}"
    f19_args = ["--specimen", f"s2={files['s2'][0]}", "--kt", "0.4", "--nu", "0.45", "--x",
                str(PAPER_X), "--family-x", "", "--scales", ""]
    c, rows = run_sweep(ctx, "fig19", f19_dir, f19_args)
    checks += c
    c, results["fig19_20"] = fig19_20(ctx, rows, f19_dir)
    checks += c
    results["fig19_20"]["command"] = ("scripts/micro_macro_sweep.py --out DIR " +
                                      " ".join(f19_args))
    # Several packings of each specimen, rigid only: how much of SDEM against Voigt is the
    # particular packing, and how much the strain measure.
    seeds = seed_files(ctx, files)
    pack_args = []
    for entries in seeds.values():
        for short, path, _ in entries:
            pack_args += ["--specimen", f"{short}={path}"]
    pack_hash = hashlib.sha256("".join(h for e in seeds.values() for _, _, h in e)
                               .encode()).hexdigest()[:10]
    pack_dir = ctx.out / f"sweep-packings-{pack_hash}"
    pack_args += ["--kt", KT, "--nu", "", "--family-x", "", "--scales", ""]
    c, rows = run_sweep(ctx, "packings", pack_dir, pack_args)
    checks += c
    scatter = packing_scatter(rows)
    checks += scatter_checks(scatter)
    bounds = affine_bounds(ctx, seeds, rows)
    checks += affine_checks(bounds)
    results["packings"] = {"scatter": scatter, "affine": bounds, "dir": str(pack_dir),
                           "command": "scripts/micro_macro_sweep.py --out DIR " +
                                      " ".join(pack_args)}
    # SDEM against Voigt per k_t/k_n (Figs. 21-22: "agree very well" in the paper).
    for spec, per_kt in results["main"]["summary"].items():
        for kt, v in per_kt.items():
            if isinstance(v, dict) and "rigid" in v and v["voigt"]["E_hat"] > 0:
                v["rigid_vs_voigt_E_hat"] = v["rigid"]["E_hat"] / v["voigt"]["E_hat"] - 1
                v["rigid_minus_voigt_nu"] = v["rigid"]["nu"] - v["voigt"]["nu"]
    write_json(ctx.out / "results.json", results)
    return checks
