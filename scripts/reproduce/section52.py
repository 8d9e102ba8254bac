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
  packings    rigid runs at every k_t/k_n of the main grid on packings of both specimens from
              other seeds (specimen 1: seeds 1-4, specimen 2: seeds 2-4; the same statistics):
              the scatter of SDEM against Voigt between packings, with E from Bagi's strain
              (Eq. 43, the paper's) and from the plates' travel (Eq. 57).
Each sweep is resumable (a finished run is never redone) and works in a directory named after
the specimens' content, so a changed packing starts a fresh sweep instead of mixing runs.
The failure runs of Figs. 14-18 are the failure section's (failure.py).

--quick: the sweep's two small built-in specimens (about 250 particles, D = H = 10 mm) on a small
grid (k_t/k_n 0, 0.5; nu_p 0.05, 0.45; family k_n/(E_p rho) 1; scales 1, 0.1), with the paper's
trends and the similarity as checks.
"""
import csv
import hashlib

from .common import Check, file_hash, packing_code_hash, write_json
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
    results["packings"] = {"scatter": scatter, "dir": str(pack_dir),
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
