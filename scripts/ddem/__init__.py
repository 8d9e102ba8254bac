"""Reading ddem run directories and the shared parts of the ddem scripts.

    from ddem import Run
    run = Run("out/uniaxial")
    run.series["applied_load"]        # numpy array, one value per series row
    run.snapshot(-1).stress.zz        # last snapshot listed in particles.xdmf, sorted by id

Modules: run (Run), tables (CSV files), snapshots (particles.xdmf, snapshots, broken_bonds.h5),
scenario (scenario YAML, summary.txt), units (column units, reference values), common (Failure, fail, note, say, fmt, main_guard),
runner (mpirun command lines and environment, errors from a run's output).
"""
from .common import (Failure, MissingOutput, fail, fmt, main_guard, make_dir, note, say,
                     write_csv)
from .run import Run
from .scenario import Summary, read_scenario, read_summary
from .snapshots import (TENSOR_COMPONENTS, BrokenBonds, Snapshot, SnapshotEntry,
                        SymmetricTensors, read_broken_bonds, read_particle_file, read_snapshot,
                        read_snapshot_index)
from .units import UNITS, Reference, axis_label, reference_marks, unit_of
from .tables import (TIMING_PHASES, TIMING_RESOURCES, Table, read_macro, read_records,
                     read_series, read_table, read_timings)

__all__ = [
    "Run", "Failure", "MissingOutput", "fail", "fmt", "main_guard", "make_dir", "note", "say",
    "write_csv", "Summary", "read_scenario", "read_summary", "TENSOR_COMPONENTS", "BrokenBonds",
    "Snapshot", "SnapshotEntry", "SymmetricTensors", "read_broken_bonds", "read_particle_file",
    "read_snapshot", "read_snapshot_index", "TIMING_PHASES", "TIMING_RESOURCES", "Table",
    "read_macro", "read_records", "read_series", "read_table", "read_timings", "UNITS",
    "Reference", "axis_label", "reference_marks", "unit_of"]
