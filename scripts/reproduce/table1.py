"""Paper Section 5.1, Table 1 and Appendix A: uniaxial compression of the 9 x 9 x 20 simple-cubic
cuboid. The closed form (Appendix A with the corrected Eq. A18) against the numbers printed in
Table 1, then the four scenarios of examples/simple_cubic/ run with ddem against the closed form.
The runs take seconds, so --quick runs them all too."""
import csv
import math

from .common import Check, check_close, file_hash, write_json

NAME = "table1"
TITLE = "Section 5.1, Table 1, Appendix A: simple-cubic cuboid"
ORDER = 10

# Table 1 of the paper as printed: E_p -> (k_n/(E_p rho), k', h', k'', h'', Delta H, u_x).
PAPER = {
    1.5e11: (0.667, 6.11e7, 1.64e-4, 6.77e7, 1.48e-4, 3.08e-3, 8.40e-5),
    2.0e11: (0.500, 6.77e7, 1.48e-4, 7.36e7, 1.36e-4, 2.78e-3, 6.30e-5),
    2.5e11: (0.400, 7.24e7, 1.38e-4, 7.77e7, 1.29e-4, 2.61e-3, 5.04e-5),
}
COLUMNS = ("x", "k1", "h1", "k2", "h2", "dH", "ux")
RHO, KN, NU, FORCE, LAYERS = 1.0e-3, 1.0e8, 0.33, 1.0e4, 20
SCENARIOS = {"rigid": "rigid.yaml", 1.5e11: "deformable_E1.5e11.yaml",
             2.0e11: "deformable_E2.0e11.yaml", 2.5e11: "deformable_E2.5e11.yaml"}
# The tolerances of mpitest_simple_cubic: the explicit dynamic run approaches the static
# solution with a small inertial and damping remainder at t = 1.2 ms.
TOL_DH, TOL_UX = 0.01, 0.03


def closed_form(E):
    """Appendix A: k' internal pairs (A13), k'' pairs with an end particle (corrected A18)."""
    k1 = math.pi * E * RHO * KN / (3 * KN + math.pi * E * RHO)
    k2 = 4 * math.pi * E * RHO * KN / (9 * KN + 4 * math.pi * E * RHO)
    h1, h2 = FORCE / k1, FORCE / k2
    dH = (LAYERS - 3) * h1 + 2 * h2
    ux = 8 * RHO * NU * 3 * FORCE / (2 * math.pi * E * RHO ** 2)
    return dict(x=KN / (E * RHO), k1=k1, h1=h1, k2=k2, h2=h2, dH=dH, ux=ux)


def last_row(series_path):
    with open(series_path) as f:
        rows = list(csv.DictReader(f))
    return {k: float(v) for k, v in rows[-1].items()}


def run_case(ctx, case, scenario):
    out_dir = ctx.out / "runs" / str(case)
    cmd = ctx.ddem_cmd("run", scenario, "--overwrite", "--set", f"output.directory={out_dir}")

    def work():
        ctx.run(cmd, f"run_{case}")
        row = last_row(out_dir / "series.csv")
        return {"time": row["time"], "shortening": row["shortening"], "ux": row["probe_ux"]}

    return ctx.cached(f"run_{case}", {"scenario": file_hash(scenario), "np": ctx.np}, work)


def run(ctx):
    checks, results = [], {"closed_form": {}, "runs": {}}
    # 1. The closed form reproduces the printed table (3 significant digits: half a unit of the
    #    last printed digit, relative, is at most 0.5/100 = 0.5% for a mantissa >= 1.00).
    for E, printed in PAPER.items():
        cf = closed_form(E)
        results["closed_form"][f"{E:.1e}"] = {"ddem": cf, "paper": dict(zip(COLUMNS, printed))}
        for col, value in zip(COLUMNS, printed):
            mantissa = abs(value) / 10 ** math.floor(math.log10(abs(value)))
            tol = 0.005 / mantissa
            checks.append(check_close(f"Table 1 E_p={E:.1e} {col}: closed form vs printed",
                                      cf[col], value, tol))
    # 2. ddem's four runs against the closed form.
    examples = ctx.repo / "examples" / "simple_cubic"
    for case, name in SCENARIOS.items():
        got = run_case(ctx, case, examples / name)
        if case == "rigid":
            expected = {"dH": (LAYERS - 1) * FORCE / KN, "ux": 0.0}
        else:
            expected = closed_form(case)
        label = "rigid" if case == "rigid" else f"E_p={case:.1e}"
        results["runs"][label] = {"shortening": got["shortening"], "ux": got["ux"],
                                  "expected_shortening": expected["dH"],
                                  "expected_ux": expected["ux"],
                                  "command": f"mpirun -n {ctx.np} build/ddem run "
                                             f"examples/simple_cubic/{name}"}
        checks.append(check_close(f"{label}: Delta H against Appendix A", got["shortening"],
                                  expected["dH"], TOL_DH, " m"))
        if case == "rigid":
            ok = abs(got["ux"]) <= 1e-3 * expected["dH"]
            checks.append(Check(f"{label}: u_x = 0 (rigid particles do not deform)", ok,
                                f"|u_x| = {abs(got['ux']):.3g} m (tolerance 1e-3 Delta H)"))
        else:
            checks.append(check_close(f"{label}: u_x against Appendix A", got["ux"],
                                      expected["ux"], TOL_UX, " m"))
    write_json(ctx.out / "results.json", results)
    return checks
