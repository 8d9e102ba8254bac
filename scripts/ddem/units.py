"""Units of the columns ddem writes (series.csv, macro.csv) and the scenario's reference values
against the columns they are for, for plots and tables.

    from ddem.units import axis_label, reference_marks
    axis_label("applied_load")             # 'applied_load [N]'
    reference_marks(run.scenario)          # {'shortening': Reference(1.9e-3, 1.2e-3, ...)}
"""
from collections import namedtuple

# series.csv (src/run/runner.cpp series_columns) and macro.csv (src/run/uniaxial.cpp); "-" is
# a count or a dimensionless ratio. Per-wall columns <wall>_fx, _fy, _fz, _travel: WALL_SUFFIXES.
UNITS = {
    "time": "s", "step": "-", "applied_load": "N", "shortening": "m", "probe_ux": "m",
    "probe_uy": "m", "probe_uz": "m", "kinetic_energy": "J", "elastic_energy": "J",
    "energy_ratio": "-", "bonds_intact": "-", "bonds_broken": "-", "contacts": "-",
    "max_speed": "m/s", "wall_time": "s", "solver_iterations": "-",
    "solver_linear_iterations": "-", "solver_function_evals": "-", "solver_residual": "-",
    "force_plate": "N", "force_base": "N", "height": "m", "stress_plate": "Pa",
    "stress_avg": "Pa", "stress_avg_pp": "Pa", "stress_rel_diff": "-", "strain_plate": "-",
    "strain_axial": "-", "strain_radial": "-", "poisson": "-",
}
WALL_SUFFIXES = {"_fx": "N", "_fy": "N", "_fz": "N", "_travel": "m"}

# The scenario's `reference` keys and the series column each is for.
REFERENCE_COLUMNS = {"shortening": "shortening", "probe_ux": "probe_ux"}

Reference = namedtuple("Reference", "value time source")
Reference.__doc__ = """A reference value of the scenario: the value, the time it is for (s; None
if the scenario gives none) and where it comes from."""


def unit_of(column):
    """The unit of a column ('-' for counts and ratios), or None if ddem does not know it."""
    if column in UNITS:
        return UNITS[column]
    for suffix, unit in WALL_SUFFIXES.items():
        if column.endswith(suffix) and len(column) > len(suffix):
            return unit
    return None


def axis_label(column):
    """'column [unit]'; the bare name for a column of unknown unit."""
    unit = unit_of(column)
    return column if unit is None else f"{column} [{unit}]"


def reference_marks(scenario):
    """{series column: Reference} for the scenario's reference values ({} without any); the
    time is reference.time (the scenario file's own time.end unless given)."""
    ref = (scenario or {}).get("reference") or {}
    marks = {}
    for key, column in REFERENCE_COLUMNS.items():
        if ref.get(key) is not None:
            t = ref.get("time")
            marks[column] = Reference(float(ref[key]), None if t is None else float(t),
                                      ref.get("source", ""))
    return marks
