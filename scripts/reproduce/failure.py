"""Paper Section 5.2, Figures 14-18: specimens 1 and 2 compressed between the plates through
failure, rigid (SDEM) and deformable (DDEM, the lagged scheme).

Full mode: the two Table 2 specimens (generated as in the section52 section, cached in
ctx.out/specimens/), each with its Table 3 column (examples/specimens/specimen1_packing.yaml and
specimen2_packing.yaml: bond strengths, plates at 0.5 m/s, DDEM E_p and nu_p) to 1.8 ms of plate
travel (0.9 mm, 1.8% plate strain), rigid and deformable, on ctx.np ranks. Each run writes a
checkpoint every 10 minutes of wall time and is restarted from it after an interruption; a
finished run (its analyze.json) is never redone. Four runs of 209,556 steps: about an hour for
specimen 1 and four for specimen 2 on one core here.

--quick: specimen 1's scenario on a packing in a cylinder D = H = 15 mm (about 300 particles),
the plates at the paper's 0.5 m/s (so 3.3 times its strain rate), to 2.4% plate strain (about
84,000 steps, a minute).

From each run: E and nu (`ddem analyze`, Bagi's strain over 10-50% of the peak stress), the peak
plate stress and the plate strain and displacement at the peak, the bonds broken by then and at
the end, the share broken in tension (mode 1, broken_bonds.h5), the stress left at the end.
Checks (what the paper's Figs. 14-15 show for specimen 1, expected of specimen 2 too, whose
failure the paper gives as pictures only): each run goes through its peak (the stress at the end
below 60% of the peak), and the deformable specimen is softer (lower E) and peaks at a larger
plate displacement than the rigid one. The paper's specimen-1 displacements at failure (0.40 mm
SDEM, 0.55 mm DDEM) are set beside ddem's as numbers, without a tolerance: ddem's packing is not
the paper's packing.
"""
import csv
import hashlib
import json

from ddem import Run

from .common import Check, file_hash, pyplot, write_json
from . import section52

NAME = "failure"
TITLE = "Section 5.2, Figures 14-18: specimens 1 and 2 through failure"
ORDER = 55

T_END = 1.8e-3  # s: 0.9 mm of plate travel at 0.5 m/s
PAPER_PEAK_DISPLACEMENT_MM = {"rigid": 0.40, "ddem": 0.55}  # specimen 1, Figs. 14-15
SCENARIOS = {"s1": "specimen1_packing.yaml", "s2": "specimen2_packing.yaml"}
MODELS = {"rigid": ["--set", "material.deformable=false"], "ddem": ["--set", "scheme=lagged"]}
QUICK_SIZE = 0.015  # m: D = H of the quick cylinder


def broken_bond_modes(path):
    """(count, share of mode 1) of the bonds in broken_bonds.h5."""
    import h5py
    import numpy as np
    with h5py.File(path, "r") as f:
        mode = np.asarray(f["mode"][...]) if "mode" in f else np.zeros(0)
    return int(mode.size), float(np.mean(mode == 1)) if mode.size else 0.0


def macro_summary(path):
    """Bonds broken at the peak plate stress and at the end, and the end stress over the peak."""
    with open(path) as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise RuntimeError(f"{path}: no rows")
    peak = max(rows, key=lambda r: float(r["stress_plate"]))
    return {"peak_time": float(peak["time"]),
            "bonds_broken_at_peak": int(float(peak["bonds_broken"])),
            "bonds_broken_at_end": int(float(rows[-1]["bonds_broken"])),
            "end_over_peak_stress": float(rows[-1]["stress_plate"]) / float(peak["stress_plate"]),
            "end_time": float(rows[-1]["time"])}


QUASI_STATIC_RATIO = 0.05  # the paper's bound on kinetic / elastic energy (Section 5.1, ref. 43-44)


def energy_ratio(run_dir):
    """[(time in s, kinetic / elastic strain energy)] of the run's series.csv."""
    series = Run(run_dir).series
    if series is None:
        raise RuntimeError(f"{run_dir}: no series.csv")
    return list(zip(series["time"], series["energy_ratio"]))


def energy_ratio_summary(run_dir, peak_time):
    """Fig. 15: the kinetic / elastic strain energy ratio after the initial stage (the first
    tenth of the time up to the peak, while the plate contacts settle), up to the peak and over
    the whole run."""
    rows = energy_ratio(run_dir)
    start = 0.1 * peak_time
    to_peak = [q for t, q in rows if start <= t <= peak_time]
    after = [q for t, q in rows if t >= start]
    if not to_peak:
        raise RuntimeError(f"{run_dir}: no rows between {start:g} s and the peak at "
                           f"{peak_time:g} s")
    return {"energy_ratio_max_to_peak": float(max(to_peak)),
            "energy_ratio_median_to_peak": float(sorted(to_peak)[len(to_peak) // 2]),
            "energy_ratio_max": float(max(after))}


def finished(run_dir):
    summary = run_dir / "summary.txt"
    return summary.exists() and "final state" in summary.read_text()


def run_one(ctx, label, scenario, sets, height, t_end):
    """One compression, resumed from its checkpoint if it was interrupted; its numbers. The
    directory is named after the inputs, so that a changed scenario, specimen or end time starts
    a new run instead of reusing an old one."""
    key = hashlib.sha256(json.dumps([file_hash(scenario), [str(a) for a in sets], t_end])
                         .encode()).hexdigest()[:10]
    run_dir = ctx.out / "runs" / f"{label}-{key}"
    if not finished(run_dir):
        checkpoint = run_dir / "checkpoint.h5"
        if checkpoint.exists():
            ctx.log(f"{label}: restart from {checkpoint}")
            ctx.run(ctx.ddem_cmd("run", "--restart", checkpoint, "--quiet"), f"run_{label}")
        else:
            ctx.log(f"{label}: run to t = {t_end:g} s")
            ctx.run(ctx.ddem_cmd("run", scenario, *sets, "--set", f"output.directory={run_dir}",
                                 "--set", f"time.end={t_end}", "--set", "checkpoint.interval=600",
                                 "--quiet", "--overwrite"), f"run_{label}")
    ctx.run([str(ctx.ddem), "analyze", str(run_dir), "--json", str(run_dir / "analyze.json")],
            f"analyze_{label}")
    got = json.loads((run_dir / "analyze.json").read_text())
    out = {k: got[k] for k in ("particles", "E", "E_correlation", "nu", "peak_stress",
                               "peak_strain_plate")}
    out["peak_displacement_mm"] = 1e3 * got["peak_strain_plate"] * height
    out.update(macro_summary(run_dir / "macro.csv"))
    out.update(energy_ratio_summary(run_dir, out["peak_time"]))
    out["bonds_broken"], out["tensile_share"] = broken_bond_modes(run_dir / "broken_bonds.h5")
    out["dir"] = str(run_dir)
    return out


def quick_scenario(ctx):
    """Specimen 1's scenario, shrunk to a D = H = QUICK_SIZE cylinder (plates at 0.5 m/s)."""
    import yaml
    src = ctx.repo / "examples" / "specimens" / SCENARIOS["s1"]
    sc = yaml.safe_load(src.read_text())
    sc["specimen"]["packing"]["cylinder"] = {"diameter": QUICK_SIZE, "height": QUICK_SIZE}
    for wall in sc["walls"]:
        if wall["name"] == "top_plate":
            wall["point"] = [0, 0, QUICK_SIZE]
    sc["output"]["snapshot_every"] = 1000000
    path = ctx.out / "quick_specimen1.yaml"
    path.write_text(yaml.safe_dump(sc, sort_keys=False))
    return path


def checks_for(tag, runs):
    rigid, ddem = runs["rigid"], runs["ddem"]
    checks = []
    for model, r in runs.items():
        checks.append(Check(f"{tag} {model}: the run goes through its peak (stress at the end "
                            "below 60% of the peak)", r["end_over_peak_stress"] < 0.6,
                            f"end/peak {r['end_over_peak_stress']:.3f}, peak "
                            f"{r['peak_stress'] / 1e6:.1f} MPa at "
                            f"{r['peak_displacement_mm']:.3f} mm"))
        checks.append(Check(f"{tag} {model}: quasi-static up to the peak (Fig. 15: kinetic / "
                            f"elastic energy below {QUASI_STATIC_RATIO:g} after the first tenth)",
                            r["energy_ratio_max_to_peak"] < QUASI_STATIC_RATIO,
                            f"max {r['energy_ratio_max_to_peak']:.2e}, median "
                            f"{r['energy_ratio_median_to_peak']:.2e} up to the peak; max "
                            f"{r['energy_ratio_max']:.2e} over the whole run"))
    checks.append(Check(f"{tag}: DDEM softer than SDEM (E lower)", ddem["E"] < rigid["E"],
                        f"E {ddem['E'] / 1e9:.2f} against {rigid['E'] / 1e9:.2f} GPa"))
    ratio = ddem["peak_displacement_mm"] / rigid["peak_displacement_mm"]
    checks.append(Check(f"{tag}: DDEM peaks at a larger plate displacement than SDEM",
                        ratio > 1.0, f"{ddem['peak_displacement_mm']:.3f} against "
                                     f"{rigid['peak_displacement_mm']:.3f} mm: ratio {ratio:.3f} "
                                     "(paper, specimen 1: 0.55/0.40 = 1.375)"))
    return checks


def energy_figure(ctx, short, title, runs, velocity=0.5):
    """Fig. 15: the kinetic / elastic strain energy ratio against the plate displacement
    (velocity x time) of both runs, the peaks marked."""
    plt = pyplot(ctx, "energy figure")
    if plt is None:
        return
    fig, ax = plt.subplots(figsize=(6, 4))
    for model, label, colour in (("rigid", "SDEM (rigid)", "tab:blue"),
                                 ("ddem", "DDEM", "tab:red")):
        rows = energy_ratio(runs[model]["dir"])
        ax.semilogy([1e3 * velocity * t for t, _ in rows], [max(q, 1e-8) for _, q in rows],
                    color=colour, lw=0.8, label=label)
        ax.axvline(1e3 * velocity * runs[model]["peak_time"], color=colour, ls=":", lw=0.8)
    ax.axhline(QUASI_STATIC_RATIO, color="k", ls="--", lw=0.8, label="0.05 (quasi-static bound)")
    ax.set_xlabel("plate displacement (mm)")
    ax.set_ylabel("kinetic / elastic strain energy")
    ax.set_ylim(1e-5, 1)
    ax.set_title(f"Fig. 15: {title} (dotted: the peaks)", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    path = ctx.figures / f"energy_{short}.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    ctx.log(f"wrote {path}")


FIGURE_SLAB = {"s1": 5e-3, "s2": 5e-3, "quick": None}  # m; None: a tenth of the extent


def failure_figure(ctx, short, title, runs):
    """The failure patterns of the runs (rigid, DDEM) side by side; a check that both panels
    show failures. None without matplotlib."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        ctx.log("matplotlib missing: no failure figure")
        return None
    import plot_failure
    logs = [Run(runs[m]["dir"]).broken_bonds for m in MODELS]
    path = ctx.figures / f"failure_{short}.png"
    counts = [len(log) if log is not None else 0 for log in logs]
    if not any(counts):
        return Check(f"{title}: the failure figure shows failures of both runs", False,
                     "no bond failed in either run")
    shown = plot_failure.draw(logs, [f"{title}, {m}" for m in ("SDEM (rigid)", "DDEM")], path,
                              slab=FIGURE_SLAB[short], dpi=110)
    ctx.log(f"wrote {path}")
    return Check(f"{title}: the failure figure shows failures of both runs (central slab)",
                 all(n > 0 for n in shown),
                 f"{path.name}: {shown[0]} and {shown[1]} failures in the slab of {counts[0]} and "
                 f"{counts[1]}")


def run(ctx):
    results, checks = {}, []
    if ctx.quick:
        scenario = quick_scenario(ctx)
        specimen = ctx.out / "quick_specimen1.h5"
        inputs = {"scenario": file_hash(scenario)}
        ctx.cached("quick_specimen", inputs, lambda: ctx.run(
            ctx.ddem_cmd("generate", scenario, "--out", specimen, np=1),
            "generate_quick").returncode)
        sets = ["--set", f"specimen={{file: {specimen}}}"]
        t_end = 0.024 * QUICK_SIZE / 0.5  # 2.4% plate strain at 0.5 m/s
        runs = {m: run_one(ctx, f"quick_{m}", scenario, sets + extra, QUICK_SIZE, t_end)
                for m, extra in MODELS.items()}
        results["quick"] = runs
        checks += checks_for("quick (D = H = 15 mm)", runs)
        energy_figure(ctx, "quick", "quick specimen", runs)
        figure = failure_figure(ctx, "quick", "quick specimen", runs)
        if figure:
            checks.append(figure)
        write_json(ctx.out / "results.json", results)
        return checks
    files = section52.specimen_files(ctx)
    for short, (path, _) in files.items():
        scenario = ctx.repo / "examples" / "specimens" / SCENARIOS[short]
        sets = ["--set", f"specimen={{file: {path}}}"]
        runs = {m: run_one(ctx, f"{short}_{m}", scenario, sets + extra, 0.05, T_END)
                for m, extra in MODELS.items()}
        results[short] = runs
        checks += checks_for(f"specimen {short[1]}", runs)
        energy_figure(ctx, short, f"specimen {short[1]}", runs)
        figure = failure_figure(ctx, short, f"specimen {short[1]}", runs)
        if figure:
            checks.append(figure)
        if short == "s1":
            for model, mm in PAPER_PEAK_DISPLACEMENT_MM.items():
                runs[model]["paper_peak_displacement_mm"] = mm
        write_json(ctx.out / "results.json", results)
    return checks
