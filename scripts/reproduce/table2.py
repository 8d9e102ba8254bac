"""Paper Section 5.2, Table 2: the dense specimens 1 and 2 (cylinder D = H = 50 mm).

Both specimens are generated with `ddem generate` from examples/specimens/specimen{1,2}_packing.yaml
at the paper's porosity (specimen.packing.porosity = Table 2's e: the porosity is fixed by the
radius draws, the compaction decides how the overlaps are spread), cached in ctx.out/specimens/.
Each is compared with Table 2 (N_p, mean radius, SD, COV, rho_max/rho_min, N_c, n_c, e); the
contacts are counted at the gap tolerances 0, 0.01, 0.05 (a pair is a contact when its gap
|x_j - x_i| - rho_i - rho_j <= T (rho_i + rho_j) / 2, T relative to the pair's mean radius, the
rule of `ddem stats` and of the solver's bonds), and the overlap distribution is reported
(overlap / smaller radius: quantiles, share of pairs above 1, 5, 10%). --quick does the same on
a small specimen-1-like cylinder (D = H = 12 mm, about 1,000 particles, seconds).
"""
import json
import math
import re
import time

from .common import Check, check_close, file_hash, packing_code_hash, write_json

NAME = "table2"
TITLE = "Section 5.2, Table 2: dense specimens 1 and 2"
ORDER = 20

# Table 2 of the paper.
PAPER = {
    "specimen1": dict(N_p=11118, mean=1.116637, rmin=0.390000, rmax=2.031000, ratio=5.207692,
                      sd=0.240521, cov=0.215397, N_c=53790, n_c=9.676201, e=0.246246),
    "specimen2": dict(N_p=28811, mean=0.824765, rmin=0.363000, rmax=1.415680, ratio=3.899945,
                      sd=0.143870, cov=0.174437, N_c=147527, n_c=10.241019, e=0.246694),
}
SCENARIOS = {"specimen1": "specimen1_packing.yaml", "specimen2": "specimen2_packing.yaml"}
TOLERANCES = (0.0, 0.01, 0.05)
TARGET_NC, TARGET_TOL, TARGET_E = 9.5, 0.05, 0.25  # issue 15 item 1

# --quick: specimen 1's radius distribution scaled by 0.6 in a 12 mm cylinder.
QUICK = dict(diameter=0.012, height=0.012, mean=0.6 * 1.116637e-3, std=0.6 * 0.240521e-3,
             min=0.6 * 0.39e-3, max=0.6 * 2.031e-3, porosity=0.246246, seed=1)


def generate(ctx, label, scenario, sets):
    """ddem generate into ctx.out/specimens/<label>.h5, on the --np ranks (a packing has the
    same bits on any rank count). Returns the wall time, s."""
    spec_dir = ctx.out / "specimens"
    spec_dir.mkdir(exist_ok=True)
    path = spec_dir / f"{label}.h5"
    if path.exists():
        path.unlink()  # a file of an earlier, different generation (the cache said so)
    cmd = ctx.ddem_cmd("generate", scenario, "--out", path, "--gap-tolerance", TARGET_TOL)
    for s in sets:
        cmd += ["--set", s]
    t0 = time.monotonic()
    ctx.run(cmd, f"generate_{label}")
    return time.monotonic() - t0


def pair_gaps(x, r, reach):
    """Gaps of every pair closer than `reach` beyond touching (scipy cKDTree), with the pair's
    radii."""
    import numpy as np
    from scipy.spatial import cKDTree
    pairs = cKDTree(x).query_pairs(2 * r.max() + reach, output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    gap = np.linalg.norm(x[j] - x[i], axis=1) - r[i] - r[j]
    return gap, r[i], r[j], i, j


def statistics(path, d, h):
    """Table 2 rows and the overlap distribution of a particle file (cylinder D = d, H = h with
    its bottom centre at the origin, the packing layout)."""
    domain_volume = math.pi / 4 * d * d * h
    import numpy as np
    import h5py
    with h5py.File(path, "r") as f:
        x = np.asarray(f["position"][...], dtype=float)
        r = np.asarray(f["radius"][...], dtype=float)
    gap, ri, rj, i_of, j_of = pair_gaps(x, r, TARGET_TOL * r.max())
    mean_pair = 0.5 * (ri + rj)
    n = len(r)
    st = dict(N_p=n, mean=r.mean() * 1e3, rmin=r.min() * 1e3, rmax=r.max() * 1e3,
              ratio=r.max() / r.min(), sd=r.std() * 1e3, cov=r.std() / r.mean(),
              e=1 - (4 / 3 * math.pi * (r ** 3).sum()) / domain_volume)
    st["contacts"] = {}
    for tol in TOLERANCES:
        nc = int((gap <= tol * mean_pair).sum())
        st["contacts"][f"{tol:g}"] = dict(N_c=nc, n_c=2 * nc / n)
    st["N_c"], st["n_c"] = st["contacts"][f"{TARGET_TOL:g}"].values()
    # Interior particles (surface at least 2 mean radii from every wall): the bulk coordination,
    # without the wall layer whose particles have neighbours on one side only.
    counted = gap <= TARGET_TOL * mean_pair
    degree = np.bincount(np.concatenate([i_of[counted], j_of[counted]]), minlength=n)
    clear = 2 * r.mean()
    interior = ((np.hypot(x[:, 0], x[:, 1]) + r <= d / 2 - clear) & (x[:, 2] - r >= clear) &
                (x[:, 2] + r <= h - clear))
    st["interior_particles"] = int(interior.sum())
    st["n_c_interior"] = float(degree[interior].mean())
    st["n_c_wall_layer"] = float(degree[~interior].mean())
    st["rattlers"] = float((degree < 4).mean())  # share of particles with fewer than 4 contacts
    # The porosity is fixed by the draws: they stop once the solid volume reaches (1 - e) V, so
    # e lies in (target - v_last / V, target], v_last <= the largest sphere's volume.
    st["largest_sphere_volume_share"] = 4 / 3 * math.pi * r.max() ** 3 / domain_volume
    ov = -gap[gap < 0] / np.minimum(ri, rj)[gap < 0]
    q = np.quantile(ov, [0.5, 0.9, 0.99]) if len(ov) else [0, 0, 0]
    st["overlap"] = dict(pairs=int(len(ov)), mean=float(ov.mean()) if len(ov) else 0.0,
                         median=float(q[0]), p90=float(q[1]), p99=float(q[2]),
                         max=float(ov.max()) if len(ov) else 0.0,
                         above_1pct=float((ov > 0.01).mean()) if len(ov) else 0.0,
                         above_5pct=float((ov > 0.05).mean()) if len(ov) else 0.0,
                         above_10pct=float((ov > 0.10).mean()) if len(ov) else 0.0)
    # The gap tolerance at which n_c would equal a given value (the paper's): the k-th smallest
    # relative gap, k = n_c N / 2.
    rel = np.sort(gap / mean_pair)
    st["tolerance_for"] = lambda nc_target: float(rel[max(0, int(nc_target * n / 2) - 1)])
    # Lens volumes of the overlapping pairs: porosity with overlaps counted once.
    h, d = -gap[gap < 0], (ri + rj + gap)[gap < 0]
    a, b = ri[gap < 0], rj[gap < 0]
    lens = (math.pi * h * h * (d * d + 2 * d * (a + b) - 3 * (a - b) ** 2) / (12 * d)).sum()
    st["e_overlaps_once"] = st["e"] + lens / domain_volume
    return st


def ddem_stats_nc(ctx, label, path, d, h):
    """n_c of `ddem stats` at the target tolerance (the C++ count, to check this script's)."""
    log = ctx.out / f"stats_{label}.log"
    ctx.run([str(ctx.ddem), "stats", str(path), "--cylinder", str(d), str(h), "--gap-tolerance",
             str(TARGET_TOL)], f"stats_{label}")
    m = re.search(r"Coordination number, n_c\s+([0-9.]+)", log.read_text())
    return float(m.group(1))


def one_specimen(ctx, label, scenario, sets, d, h, paper):
    inputs = {"scenario": file_hash(scenario), "sets": sets,
              "packing_code": packing_code_hash(ctx.repo)}

    def work():
        seconds = generate(ctx, label, scenario, sets)
        path = ctx.out / "specimens" / f"{label}.h5"
        st = statistics(path, d, h)
        tol_for = st.pop("tolerance_for")
        st["tolerance_for_paper_nc"] = tol_for(paper["n_c"]) if paper else None
        st["ddem_stats_n_c"] = ddem_stats_nc(ctx, label, path, d, h)
        st["generation_seconds"] = seconds
        return st

    return ctx.cached(f"specimen_{label}", inputs, work)


def checks_for(label, st, paper, e_target):
    lo = e_target - st["largest_sphere_volume_share"]
    out = [Check(f"{label}: porosity e <= {TARGET_E}, in (target - largest sphere / V, target]",
                 st["e"] <= TARGET_E and lo < st["e"] <= e_target + 1e-12,
                 f"e = {st['e']:.6f} in ({lo:.6f}, {e_target}]"),
           Check(f"{label}: n_c{'' if paper else ' of the interior'} >= {TARGET_NC} at gap "
                 f"tolerance {TARGET_TOL}",
                 (st["n_c"] if paper else st["n_c_interior"]) >= TARGET_NC,
                 f"n_c = {st['n_c']:.4f} (N_c = {st['N_c']}), interior "
                 f"{st['n_c_interior']:.4f} ({st['interior_particles']} particles), wall layer "
                 f"{st['n_c_wall_layer']:.4f}"),
           Check(f"{label}: ddem stats counts the same contacts as this script",
                 abs(st["ddem_stats_n_c"] - st["n_c"]) <= 1e-5,
                 f"ddem stats n_c {st['ddem_stats_n_c']:.6f}, script {st['n_c']:.6f}")]
    if paper:
        out.append(check_close(f"{label}: mean radius against Table 2", st["mean"],
                               paper["mean"], 0.01, " mm"))
        out.append(check_close(f"{label}: COV against Table 2", st["cov"], paper["cov"], 0.05))
        out.append(check_close(f"{label}: N_p against Table 2", st["N_p"], paper["N_p"], 0.03))
        out.append(Check(f"{label}: radii inside Table 2's [rho_min, rho_max]",
                         st["rmin"] >= paper["rmin"] - 1e-9 and st["rmax"] <= paper["rmax"] + 1e-9,
                         f"[{st['rmin']:.6f}, {st['rmax']:.6f}] mm"))
    return out


def run(ctx):
    checks, results = [], {"specimens": {}}
    examples = ctx.repo / "examples" / "specimens"
    if ctx.quick:
        q = QUICK
        sets = [f"specimen.packing.cylinder={{diameter: {q['diameter']}, height: {q['height']}}}",
                f"specimen.packing.radius={{distribution: normal, mean: {q['mean']}, "
                f"std: {q['std']}, min: {q['min']}, max: {q['max']}}}",
                f"specimen.packing.porosity={q['porosity']}", f"specimen.packing.seed={q['seed']}"]
        items = [("quick", examples / SCENARIOS["specimen1"], sets, q["diameter"], q["height"],
                  None, q["porosity"])]
    else:
        items = [(label, examples / SCENARIOS[label],
                  [f"specimen.packing.porosity={PAPER[label]['e']}"], 0.05, 0.05, PAPER[label],
                  PAPER[label]["e"]) for label in PAPER]
    for label, scenario, sets, d, h, paper, e_target in items:
        ctx.log(f"{label}: generating / reading the cached statistics")
        st = one_specimen(ctx, label, scenario, sets, d, h, paper)
        ctx.log(f"{label}: N_p {st['N_p']}, e {st['e']:.6f}, n_c {st['n_c']:.4f} (tol "
                f"{TARGET_TOL}), mean overlap {st['overlap']['mean']:.4f}, "
                f"{st['generation_seconds']:.0f} s")
        checks += checks_for(label, st, paper, e_target)
        cmd = (f"build/ddem generate examples/specimens/{scenario.name} --out {label}.h5 "
               + " ".join(f"--set '{s}'" for s in sets)
               + f"; build/ddem stats {label}.h5 --cylinder {d} {h} --gap-tolerance T")
        errors = ({k: st[k] / paper[k] - 1 for k in paper if isinstance(st.get(k), (int, float))}
                  if paper else {})
        results["specimens"][label] = {"ddem": st, "paper": paper, "relative_error": errors,
                                       "command": cmd}
    write_json(ctx.out / "results.json", results)
    return checks
