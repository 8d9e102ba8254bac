"""Paper Section 6 and Appendix B: stability of the lagged DDEM scheme (Figs. 28 and 30).

For each specimen and Poisson's ratio nu_p three predictions of the stable range of
x = k_n / (E_p rho):
  - Eq. B16 of the paper, x < (pi / 3) / (1 + nu_p) (the infinite simple-cubic lattice);
  - the closed form of the infinite lattice of the specimen's type (docs/schemes.md: simple cubic
    is Eq. B16; body-centred cubic x < (pi / 3) / max(8 (1 + nu_p) / 9, 4 (1 - 2 nu_p) / 3));
  - `ddem stability`'s rho(B) of the finite specimen itself (walls included): x < x0 / rho(B);
and lagged runs on either side of the `ddem stability` limit (x = (1 -+ margin) x_stab),
classified by scripts/stability_map.py, which reuses every finished run (map_result.json).

--quick: small lattices. The extrapolation of `ddem stability` on 6^3 and 10^3 lattices to the
infinite lattice against the closed form (0.5%), and stable / unstable runs at 0.97 and 1.03 times
the predicted limit (short runs: a mode with rho(B) = 1.03 grows by 1e16 in about 1250 steps).
Full mode: Fig. 28 (the 9 x 9 x 20 simple-cubic cuboid of Section 5.1, k_t = 0, six nu_p) and
Fig. 30 (the 1386-particle BCC specimen between plates, to 1.2 ms, nu_p 0.01-0.49, with the
paper's k_t = 0, with k_t / k_n = 0.05, which keeps the specimen between the plates, and with
k_t = 0 and bonds to the second neighbours as well, which keep it there too).
"""
import csv
import math

from ddem import Run

from .common import Check, file_hash, packing_code_hash, pyplot, write_json

NAME = "section6"
TITLE = "Section 6, Appendix B: stability of the lagged scheme"
ORDER = 60

KN, RHO = 1.0e8, 1.0e-3
NUS = [0.01, 0.1, 0.2, 0.3, 0.4, 0.49]
SC = "examples/simple_cubic/deformable_E2.0e11.yaml"
BCC = "examples/stability/bcc_plates.yaml"
MARGIN = 0.03          # runs at (1 -+ MARGIN) x the `ddem stability` limit
TOL_EXTRAPOLATED = 0.005
SECOND_NEIGHBOUR_BONDS = "material.bond={enabled: true, gap_tolerance: 0.35, reference: initial}"
EXTRA = 3             # further runs each way when the first two do not bracket the limit


def factor(lattice, nu):
    """rho(B) / c of the infinite lattice, c = 3 k_n / (pi E_p rho) (docs/schemes.md)."""
    if lattice == "simple_cubic":
        return max(1 + nu, 1 - 2 * nu)
    if lattice == "body_centred_cubic":
        return max(8 * (1 + nu) / 9, 4 * (1 - 2 * nu) / 3)
    if lattice == "face_centred_cubic":
        return max(1 + nu, 2 * (1 - 2 * nu))
    if lattice == "body_centred_cubic_2nd":  # bonds to the second neighbours too (<100>)
        return max(1 + nu, 7 * (1 - 2 * nu) / 3)
    raise ValueError(lattice)


def b16_crossing(lattice):
    """nu_p below which Eq. B16 promises more than the lattice's closed form (None: never)."""
    return {"body_centred_cubic": 1 / 11, "body_centred_cubic_2nd": 4 / 17}.get(lattice)


def x_closed(lattice, nu):
    return math.pi / (3 * factor(lattice, nu))


def x_b16(nu):
    return math.pi / 3 / (1 + nu)


def plates(layers_of_corners):
    """The walls of bcc_plates.yaml for a BCC lattice with n corner layers (2 n - 1 layers)."""
    top = (layers_of_corners - 1) * 4 * RHO / math.sqrt(3) + RHO
    return ("walls=[{name: bottom_plate, point: [0, 0, -1.0e-3], normal: [0, 0, 1], kn: 1.0e7, "
            "friction: 0.0, xi_n: 1.3}, {name: top_plate, point: [0, 0, " + fmt(top) + "], "
            "normal: [0, 0, -1], velocity: [0, 0, -0.05], kn: 1.0e7, friction: 0.0, xi_n: 1.3}]")


def fmt(v):
    return f"{v:.10g}"


def stability(ctx, key, scenario, sets, kn=KN, rho=RHO):
    """`ddem stability` at x0 = 1 (E_p = k_n / rho): rho(B), so that x_stab = 1 / rho(B)."""
    csv_path = ctx.out / "stability" / f"{key}.csv"
    sets = list(sets) + [f"material.E_p={fmt(kn / rho)}", "scheme=lagged"]

    def work():
        csv_path.parent.mkdir(parents=True, exist_ok=True)
        args = ["stability", ctx.repo / scenario, "--csv", csv_path, "--iterations", "6000"]
        for s in sets:
            args += ["--set", s]
        ctx.run(ctx.ddem_cmd(*args), f"stability_{key}")
        with open(csv_path) as f:
            row = next(csv.DictReader(f))
        return {k: float(v) for k, v in row.items()}

    return ctx.cached(f"stability_{key}", {"scenario": file_hash(ctx.repo / scenario),
                                           "sets": sets, "np": ctx.np}, work)


def stability_map(ctx, key, scenario, nu, xs, sets, steps_limit=None, rho=None):
    """Runs at the given x through stability_map.py (resumable); {x: classification}."""
    out = ctx.out / "maps" / key
    args = [ctx.repo / scenario, "--out", out, "--nu", fmt(nu),
            "--x", ",".join(fmt(x) for x in xs), "--no-predict", "--ddem", ctx.ddem,
            "--ranks", ctx.np, "--jobs", ctx.jobs]
    for s in sets:
        args += ["--set", s]
    if steps_limit:
        args += ["--steps-limit", steps_limit]
    if rho:
        args += ["--rho", fmt(rho)]
    ctx.script("stability_map.py", *args)
    with open(out / "stability_map.csv") as f:
        rows = list(csv.DictReader(f))
    return {float(r["x"]): r for r in rows}


def lattice_checks(ctx, results):
    """`ddem stability` on 6^3 and 10^3 lattices (no walls), extrapolated as 1/n^2, against the
    closed form; and the finite lattice below the infinite one."""
    checks = []
    for lattice, nu in [("simple_cubic", 0.1), ("body_centred_cubic", 0.01),
                        ("body_centred_cubic", 0.3)]:
        radius = {}
        for n in (6, 10):
            sets = ["walls=[]", f"specimen.lattice.type={lattice}",
                    f"specimen.lattice.counts=[{n}, {n}, {n}]", f"material.nu_p={fmt(nu)}",
                    "material.kt_over_kn=0"]
            radius[n] = stability(ctx, f"{lattice}_n{n}_nu{nu:g}", BCC, sets)["spectral_radius"]
        # At x0 = 1, c = 3 x0 / pi.
        closed = 3 / math.pi * factor(lattice, nu)
        extrapolated = (100 * radius[10] - 36 * radius[6]) / 64
        err = extrapolated / closed - 1
        name = f"{lattice} nu_p={nu:g}: rho(B) of 6^3, 10^3 extrapolated vs closed form"
        checks.append(Check(name, abs(err) <= TOL_EXTRAPOLATED,
                            f"rho(B) 6^3 {radius[6]:.5f}, 10^3 {radius[10]:.5f}, extrapolated "
                            f"{extrapolated:.5f} against {closed:.5f}: error {err:+.3%} "
                            f"(tolerance {TOL_EXTRAPOLATED:.1%})"))
        checks.append(Check(f"{lattice} nu_p={nu:g}: finite lattice below the infinite one",
                            radius[10] <= closed * (1 + 1e-5) and radius[6] < radius[10],
                            f"{radius[6]:.5f} < {radius[10]:.5f} <= {closed:.5f}"))
        results["lattices"].append({"lattice": lattice, "nu_p": nu, "rho_n6": radius[6],
                                    "rho_n10": radius[10], "extrapolated": extrapolated,
                                    "closed_form": closed, "error": err, "x0": 1.0})
    return checks


def bracket(ctx, key, scenario, nu, x_stab, sets, steps_limit, rho=None):
    """Runs at (1 -+ MARGIN) x_stab, then further out by MARGIN steps (at most EXTRA each way)
    until a stable run lies below an unstable one. Returns ({x: classification}, the two first
    classifications, (largest stable x below the smallest unstable one, that unstable x))."""
    xs = [round(x_stab * (1 - MARGIN), 4), round(x_stab * (1 + MARGIN), 4)]
    for _ in range(2 * EXTRA + 1):
        runs = stability_map(ctx, f"{key}_nu{nu:g}", scenario, nu, sorted(xs), sets, steps_limit,
                             rho)
        cls = {x: runs[x]["classification"] for x in xs}
        stable = [x for x in xs if cls[x] == "stable"]
        unstable = [x for x in xs if cls[x] == "unstable"]
        low, high = min(xs), max(xs)
        if cls[low] != "stable" and len(xs) < 2 + EXTRA:
            xs.append(round(low * (1 - MARGIN), 4))
        elif cls[high] != "unstable" and len(xs) < 2 + 2 * EXTRA:
            xs.append(round(high * (1 + MARGIN), 4))
        else:
            break
    first = [cls[xs[0]], cls[xs[1]]]
    lo = max((x for x in stable if not unstable or x < min(unstable)), default=None)
    hi = min(unstable) if unstable else None
    return cls, first, (lo, hi), runs


def curve(ctx, key, lattice, scenario, nus, sets, steps_limit, results, kn=KN, rho=RHO,
          file_rho=None):
    """One stability curve: per nu the three predictions and the runs around x_stab. lattice
    None: a packing (no closed form); file_rho: its reference radius for stability_map.py."""
    checks, rows = [], []
    for nu in nus:
        s = list(sets) + [f"material.nu_p={fmt(nu)}"]
        pred = stability(ctx, f"{key}_nu{nu:g}", scenario, s, kn, rho)
        x_stab = 1.0 / pred["spectral_radius"]
        cls, first, (lo, hi), runs = bracket(ctx, key, scenario, nu, x_stab, sets, steps_limit,
                                             file_rho)
        row = {"nu_p": nu, "x_b16": x_b16(nu),
               "x_closed": x_closed(lattice, nu) if lattice else None,
               "x_stab": x_stab, "runs": {fmt(x): c for x, c in sorted(cls.items())},
               "measured": [lo, hi],
               "final_time": max(float(r["final_time"] or 0) for r in runs.values())}
        # Fig. 28: the paper says its limits coincide with Eq. B16; Fig. 30 and Section 6.3 give
        # curves only (no numbers in the text).
        row["paper"] = x_b16(nu) if key.startswith("fig28") else None
        row["error"] = x_stab / row["paper"] - 1 if row["paper"] else None
        row["command"] = ("scripts/reproduce_paper.py --only section6 (plan " + key + "; runs "
                          "by scripts/stability_map.py under maps/" + f"{key}_nu{nu:g})")
        rows.append(row)
        if lattice is None:
            # A packing's divergent mode sits at its smallest particles, which the loading must
            # reach within the run (4.05e-5 s): the runs only bound the limit from one side.
            below_ok = all(c == "stable" for x, c in cls.items() if x < x_stab)
            checks.append(Check(f"{key} nu_p={nu:g}: ddem stability conservative, unstable "
                                f"within {(1 + MARGIN) ** (EXTRA + 1) - 1:.0%} above",
                                below_ok and hi is not None,
                                f"x_stab = {x_stab:.4f}; runs {row['runs']}; measured limit in "
                                f"({lo}, {hi})"))
            continue
        closed = f"{row['x_closed']:.4f}" if row["x_closed"] else "none"
        checks.append(Check(f"{key} nu_p={nu:g}: stable at {1 - MARGIN:g} x_stab, unstable at "
                            f"{1 + MARGIN:g} x_stab", first == ["stable", "unstable"],
                            f"x_stab = {x_stab:.4f} (closed form {closed}, "
                            f"B16 {row['x_b16']:.4f}); runs {row['runs']}; measured limit in "
                            f"({lo}, {hi})"))
        if b16_crossing(lattice) and nu < b16_crossing(lattice):
            below = [x for x, c in cls.items() if c == "unstable" and x < x_b16(nu)]
            checks.append(Check(f"{key} nu_p={nu:g}: Eq. B16 is no criterion for BCC",
                                bool(below), f"unstable runs at x = {below}, below Eq. B16's "
                                             f"limit {x_b16(nu):.4f}"))
    results["curves"][key] = {"lattice": lattice, "scenario": scenario, "sets": list(sets),
                              "steps_limit": steps_limit, "rows": rows}
    return checks


def between_plates(ctx, key):
    """The stable runs of a plan carry the load to their end: after the first tenth of the run
    both plates push on the specimen at every output, equal and opposite at the end (within 1e-6
    relative: quasi-static)."""
    bad, count = [], 0
    for path in sorted((ctx.out / "maps").glob(f"{key}_nu*/stability_map.csv")):
        with open(path) as f:
            runs = [r for r in csv.DictReader(f) if r["classification"] == "stable"]
        for r in runs:
            series = Run(path.parent / r["run_dir"]).series
            if series is None:
                raise RuntimeError(f"{path.parent / r['run_dir']}: no series.csv")
            count += 1
            top, bottom = series["top_plate_fz"], series["bottom_plate_fz"]
            late = range(len(series) // 10, len(series))
            loaded = all(top[k] > 0 and bottom[k] < 0 for k in late)
            balanced = abs(top[-1] + bottom[-1]) <= 1e-6 * abs(top[-1])
            if not (loaded and balanced):
                bad.append(f"nu {r['nu']} x {r['x']}: top {top[-1]:.6g} N, bottom "
                           f"{bottom[-1]:.6g} N")
    return Check(f"{key}: every stable run stays between the plates and carries the load",
                 count > 0 and not bad, f"{count} stable runs" + (f"; not: {bad}" if bad else
                                                                   ", loaded to the end"))


def plot(ctx, key, title, data):
    plt = pyplot(ctx, "figure")
    if plt is None:
        return
    lattice = data["lattice"]
    fig, ax = plt.subplots(figsize=(6, 4.5))
    nu = [i / 200 for i in range(1, 100)]
    ax.plot([x_b16(v) for v in nu], nu, "k--", label="Eq. B16 (simple cubic)")
    if lattice not in ("simple_cubic", None):
        ax.plot([x_closed(lattice, v) for v in nu], nu, "b-",
                label="closed form, infinite BCC lattice" +
                (" (second-neighbour bonds)" if lattice.endswith("_2nd") else ""))
    rows = data["rows"]
    ax.plot([r["x_stab"] for r in rows], [r["nu_p"] for r in rows], "g-s", ms=4,
            label="ddem stability of the specimen")
    for r in rows:
        for x, c in r["runs"].items():
            ax.plot(float(x), r["nu_p"], "o" if c == "stable" else "x",
                    color="tab:blue" if c == "stable" else "tab:red", mfc="none")
    ax.plot([], [], "o", color="tab:blue", mfc="none", label="lagged run stable")
    ax.plot([], [], "x", color="tab:red", label="lagged run unstable")
    ax.set_xlabel(r"$k_n/(E_p\rho)$")
    ax.set_ylabel(r"$\nu_p$")
    ax.set_ylim(0, 0.5)
    ax.set_title(title, fontsize=9)
    # The second-neighbour curve reaches the top corners, the others the right.
    ax.legend(fontsize=7, loc="lower right" if lattice and lattice.endswith("_2nd") else
              "upper right")
    fig.tight_layout()
    path = ctx.figures / f"section6_{key}.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    ctx.log(f"wrote {path}")


SPECIMENS = [("specimen1", "examples/specimens/specimen1_packing.yaml"),
             ("specimen2", "examples/specimens/specimen2_packing.yaml")]


def section63(ctx, results):
    """Section 6.3 on the Table 2 packings of specimens 1 and 2 (generated once each, the
    scenario's porosity): k_t = 0, unbreakable bonds, runs to 4.05e-5 s (Fig. 31),
    x = k_n / (E_p rho_mean)."""
    checks = []
    for name, scenario in SPECIMENS:
        path = ctx.out / f"{name}.h5"

        def generate(scenario=scenario, path=path, name=name):
            ctx.run(ctx.ddem_cmd("generate", ctx.repo / scenario, "--out", path, "--quiet"),
                    f"generate_{name}")
            with open(ctx.out / f"generate_{name}.log") as f:
                text = f.read()
            mean = float(text.split("Mean radius (mm)")[1].split()[0]) * 1e-3
            return {"mean_radius": mean}

        spec = ctx.cached(name, {"scenario": file_hash(ctx.repo / scenario),
                                 "packing_code": packing_code_hash(ctx.repo)}, generate,
                          binary_sensitive=False)
        if not path.exists():
            raise RuntimeError(f"{path} is missing: remove {ctx.out}/cache/{name}.json")
        rho = spec["mean_radius"]
        # Unbreakable bonds: with the examples' strengths a local divergence breaks the bonds of
        # the particle it sits at and stops there, which the classification would call stable.
        sets = [f"specimen={{file: {path}}}", "material.kt_over_kn=0", "time.end=4.05e-5",
                "material.bond.normal_strength=.inf", "material.bond.shear_strength=.inf"]
        key = f"sec63_{name}"
        checks += curve(ctx, key, None, scenario, NUS, sets, None, results, kn=3.5e7, rho=rho,
                        file_rho=rho)
        results["curves"][key]["mean_radius"] = rho
        plot(ctx, key, f"Section 6.3: {name.replace('specimen', 'specimen ')} (Table 2 "
             "packing), k_t = 0, to 4.05e-5 s", results["curves"][key])
        write_json(ctx.out / "results.json", results)  # partial results survive
    return checks


def run(ctx):
    results = {"lattices": [], "curves": {}}
    checks = lattice_checks(ctx, results)
    if ctx.quick:
        plans = [("quick_bcc", "body_centred_cubic", BCC, [0.01, 0.3],
                  ["specimen.lattice.counts=[6, 6, 6]", plates(6), "time.end=1.0e-3"], 6000,
                  "BCC 6^3 between plates (quick)"),
                 ("quick_sc", "simple_cubic", SC, [0.3],
                  ["specimen.lattice.counts=[5, 5, 10]", "material.kt_over_kn=0"], 6000,
                  "simple cubic 5 x 5 x 10 (quick)")]
    else:
        # With k_t = 0 the simple-cubic cuboid has no shear stiffness: deformable particles
        # break its symmetry at round-off and it collapses at 0.41-0.45 ms for every nu_p (rigid
        # ones keep it to the bit and never do; docs/validation.md). The lagged divergence
        # shows within about 400 steps (18 us), so the runs stop at 0.3 ms, before the collapse.
        plans = [("fig28_sc", "simple_cubic", SC, NUS,
                  ["material.kt_over_kn=0", "time.end=3.0e-4"], 30000,
                  "Fig. 28: simple cubic 9 x 9 x 20, k_t = 0, to 0.3 ms"),
                 ("fig28_sc_kt0.05", "simple_cubic", SC, [0.01], ["material.kt_over_kn=0.05"],
                  30000, "Fig. 28 at nu_p = 0.01 with k_t/k_n = 0.05"),
                 ("fig30_bcc_kt0.05", "body_centred_cubic", BCC, NUS,
                  ["material.kt_over_kn=0.05", "time.end=1.2e-3"], None,
                  "Fig. 30: BCC 1386 particles, k_t/k_n = 0.05, to 1.2 ms"),
                 ("fig30_bcc_kt0", "body_centred_cubic", BCC, NUS,
                  ["material.kt_over_kn=0", "time.end=1.2e-3"], None,
                  "Fig. 30: BCC 1386 particles, k_t = 0 (paper), to 1.2 ms"),
                 # Bonds to the second neighbours (0.309 rho apart) as well: C11 > C12, so the
                 # k_t = 0 specimen stays between the plates (docs/validation.md, Fig. 30).
                 ("fig30_bcc_2nd", "body_centred_cubic_2nd", BCC, NUS,
                  ["material.kt_over_kn=0", "time.end=1.2e-3", SECOND_NEIGHBOUR_BONDS], None,
                  "Fig. 30: BCC 1386 particles, second-neighbour bonds, k_t = 0, to 1.2 ms")]
    for key, lattice, scenario, nus, sets, limit, title in plans:
        checks += curve(ctx, key, lattice, scenario, nus, sets, limit, results)
        if key == "fig30_bcc_2nd":
            checks.append(between_plates(ctx, key))
        plot(ctx, key, title, results["curves"][key])
        write_json(ctx.out / "results.json", results)  # partial results survive
    if not ctx.quick:
        checks += section63(ctx, results)
        write_json(ctx.out / "results.json", results)
    write_json(ctx.out / "results.json", results)
    return checks
