"""Run: a ddem run directory, each output file read when first asked for."""
import os
from functools import cached_property

from .common import MissingOutput, fail
from .scenario import read_scenario, read_summary
from .snapshots import read_broken_bonds, read_snapshot, read_snapshot_index
from .tables import read_macro, read_series, read_timings


def _optional(reader, path):
    """reader(path), or None if the file does not exist (a Failure if it cannot be read)."""
    try:
        return reader(path)
    except MissingOutput:
        return None


class Run:
    """A run directory (`output.directory` of a scenario). Each property reads its file once;
    it is None when the run did not write that file (yet), and a Failure when the file is
    there but cannot be read:
      series        series.csv (Table)            timings       timings.csv (dict)
      macro         macro.csv (Table)             summary       summary.txt (Summary)
      scenario      scenario.resolved.yaml (dict) broken_bonds  broken_bonds.h5 (BrokenBonds)
      provenance    the scenario's provenance section (dict: version, commit, command line, ...)
      snapshots     the entries of particles.xdmf ([] without it), snapshot(i) reads one."""

    def __init__(self, directory):
        self.directory = os.path.abspath(directory)

    def __repr__(self):
        return f"Run({self.directory!r})"

    def path(self, name):
        """Path of a file of the run directory."""
        return os.path.join(self.directory, name)

    def has(self, name):
        return os.path.exists(self.path(name))

    @cached_property
    def series(self):
        return _optional(read_series, self.path("series.csv"))

    @cached_property
    def timings(self):
        return _optional(read_timings, self.path("timings.csv"))

    @cached_property
    def macro(self):
        return _optional(read_macro, self.path("macro.csv"))

    @cached_property
    def summary(self):
        return _optional(read_summary, self.path("summary.txt"))

    @cached_property
    def scenario(self):
        return _optional(read_scenario, self.path("scenario.resolved.yaml"))

    @cached_property
    def provenance(self):
        """How the run was made: the `provenance` section of scenario.resolved.yaml (version,
        commit, command line, overrides, ranks, hosts, start and end time, ...), or None."""
        sc = self.scenario
        return None if sc is None else sc.get("provenance")

    @cached_property
    def broken_bonds(self):
        return _optional(read_broken_bonds, self.path("broken_bonds.h5"))

    @cached_property
    def snapshots(self):
        return _optional(read_snapshot_index, self.path("particles.xdmf")) or []

    def snapshot(self, i=-1):
        """Snapshot number `i` of the index (default: the last), arrays sorted by id."""
        entries = self.snapshots
        if not entries:
            fail(f"no snapshots listed in '{self.path('particles.xdmf')}'")
        try:
            entry = entries[i]
        except IndexError:
            fail(f"snapshot {i}: the run lists {len(entries)} (0..{len(entries) - 1})")
        return read_snapshot(entry.file)
