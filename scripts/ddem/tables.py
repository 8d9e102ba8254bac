"""Readers of the CSV files of a run directory: series.csv (one row per output step), macro.csv
(the uniaxial-test record), timings.csv (one row of seconds) and any CSV table of numbers."""
import csv
import math

import numpy as np

from .common import MissingOutput, fail

# Phase columns of timings.csv (seconds, maximum over ranks), in the order ddem writes them.
TIMING_PHASES = ["integrate", "halo", "neighbor", "contact", "wall", "strain", "loads", "solve",
                 "output"]
# Phases a run may lack: `solve` (the converged scheme's strain solve) came later; read as 0.
OPTIONAL_PHASES = ["solve"]
TIMING_COLUMNS = ["ranks", "particles", "steps", "loop_seconds"] + [
    p for p in TIMING_PHASES if p not in OPTIONAL_PHASES]
# Columns after the phases (absent from runs older than them, hence not required): set-up wall
# seconds (construction of the Simulation, slowest rank) and the peak resident set size per rank
# in MiB (getrusage at the end of the run), minimum, mean and maximum over ranks.
TIMING_RESOURCES = ["setup_seconds", "peak_rss_mb_min", "peak_rss_mb_mean", "peak_rss_mb_max"]
SERIES_REQUIRED = ["time", "step", "wall_time"]
MACRO_REQUIRED = ["time", "step", "force_plate", "force_base", "height", "strain_plate",
                  "stress_plate"]


def read_csv_rows(path):
    """The rows of a CSV text file as lists of strings; Failure (MissingOutput if absent)."""
    try:
        with open(path, newline="") as f:
            return list(csv.reader(f))
    except FileNotFoundError:
        raise MissingOutput(f"'{path}' does not exist") from None
    except IsADirectoryError:
        fail(f"'{path}' is a directory")
    except OSError as e:
        fail(f"cannot read '{path}': {e.strerror}")
    except (UnicodeDecodeError, csv.Error) as e:
        fail(f"'{path}' is not a CSV text file: {e}")


class Table:
    """The columns of a CSV file whose first line names them: `table[name]` is a float64 array
    (one value per row; units as the file's writer documents them)."""

    def __init__(self, path, names, columns, incomplete_line=None):
        self.path = path
        self.names = list(names)
        self._columns = dict(zip(self.names, columns))
        # Line number of an incomplete last line that was left out (a run stopped mid-write).
        self.incomplete_line = incomplete_line

    def __getitem__(self, name):
        try:
            return self._columns[name]
        except KeyError:
            raise KeyError(f"no column '{name}' in '{self.path}'") from None

    def __contains__(self, name):
        return name in self._columns

    def __len__(self):
        return len(self._columns[self.names[0]]) if self.names else 0

    def get(self, name, default=None):
        return self._columns.get(name, default)

    def row(self, i):
        """Row `i` (negative counts from the end) as a dict name -> float."""
        return {n: float(c[i]) for n, c in self._columns.items()}

    def rows(self):
        """Every row as a dict name -> float."""
        return [self.row(i) for i in range(len(self))]


def read_table(path, required=(), what="CSV file"):
    """A Table of numbers from a CSV file with a header line. Empty lines are skipped; an
    incomplete last line is left out (Table.incomplete_line); any other line of the wrong
    length, a value that is not a number, a repeated column or a missing `required` column is a
    Failure. "nan" and "inf" are numbers."""
    rows = read_csv_rows(path)
    if not rows or not any(name.strip() for name in rows[0]):
        fail(f"'{path}' is empty (expected a header line of column names)")
    names = [name.strip() for name in rows[0]]
    if len(set(names)) != len(names):
        fail(f"'{path}' has repeated column names")
    missing = [c for c in required if c not in names]
    if missing:
        fail(f"'{path}': no column {', '.join(missing)} (is it a ddem {what}?)")
    values, incomplete = [], None
    for line_no, row in enumerate(rows[1:], start=2):
        if not row:
            continue
        if len(row) != len(names):
            if line_no == len(rows):
                incomplete = line_no
                break
            fail(f"{path}:{line_no}: {len(row)} values for {len(names)} columns")
        try:
            values.append([float(v) for v in row])
        except ValueError:
            fail(f"{path}:{line_no}: not a number in {row}")
    data = np.array(values, dtype=float).reshape(len(values), len(names))
    return Table(path, names, [data[:, k].copy() for k in range(len(names))], incomplete)


def read_series(path):
    """series.csv: one row per output step; columns time (s), step, wall_time (s) and those of
    the scenario's monitors, walls and solver."""
    return read_table(path, SERIES_REQUIRED, "series.csv")


def read_macro(path):
    """macro.csv of a plate test: time (s), step, force_plate, force_base (N), height (m),
    stress_plate (Pa), strain_plate and the other columns of the `macro` section."""
    return read_table(path, MACRO_REQUIRED, "macro.csv")


def read_timings(path):
    """timings.csv, written when a run finishes: dict of ranks, particles, steps (int) and
    loop_seconds and the TIMING_PHASES (s, maximum over ranks), and, when the run wrote them,
    the TIMING_RESOURCES (set-up s; peak RSS per rank, MiB)."""
    rows = [r for r in read_csv_rows(path) if r]
    if len(rows) != 2:
        fail(f"'{path}': expected a header and one row, found {len(rows)} non-empty line(s)")
    header = [h.strip() for h in rows[0]]
    missing = [c for c in TIMING_COLUMNS if c not in header]
    if missing:
        fail(f"'{path}': missing column(s) {', '.join(missing)}")
    if len(rows[1]) != len(header):
        fail(f"'{path}': the row has {len(rows[1])} fields, the header {len(header)}")
    out = {}
    for name, text in zip(header, rows[1]):
        try:
            out[name] = float(text)
        except ValueError:
            fail(f"'{path}': column {name}: '{text}' is not a number")
        if not math.isfinite(out[name]) or out[name] < 0:
            fail(f"'{path}': column {name}: {text} is not a finite non-negative number")
    for name in ("ranks", "particles", "steps"):
        out[name] = int(round(out[name]))
    for name in OPTIONAL_PHASES:
        out.setdefault(name, 0.0)
    # Runs before December 2026 timed the per-particle sums apart ("gather"); they are now part
    # of the contact loop, so an old file's gather counts as contact time.
    if "gather" in out:
        out["contact"] += out.pop("gather")
    return out


def read_records(path, required=(), numeric=()):
    """Rows of a CSV file as dicts of strings, the `numeric` columns as floats (for tables with
    text columns, such as a script's own results)."""
    rows = read_csv_rows(path)
    header = [h.strip() for h in rows[0]] if rows else []
    missing = [c for c in required if c not in header]
    if missing:
        fail(f"'{path}': missing column(s) {', '.join(missing)}")
    out = []
    for line_no, r in enumerate(rows[1:], start=2):
        if not r:
            continue
        d = dict(zip(header, r))
        for c in numeric:
            try:
                d[c] = float(d[c])
            except (KeyError, TypeError, ValueError):
                fail(f"'{path}' line {line_no}: column {c}: '{d.get(c, '')}' is not a number")
        out.append(d)
    if not out:
        fail(f"'{path}' has no data rows")
    return out
