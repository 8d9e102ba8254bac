#!/usr/bin/python3
"""Summarise a ddem snapshot (snapshots/snap_<step>.h5) and optionally export it to CSV."""
import argparse
import csv
import os

import numpy as np

from ddem import Run, fail, main_guard, read_snapshot
from ddem.snapshots import VIEWER_ONLY


def find_snapshot(path):
    """A snapshot file as given, or the latest snapshot that a run directory's particles.xdmf
    lists (not the newest file in snapshots/, which may be left from an earlier run)."""
    if os.path.isdir(path):
        run = Run(path)
        if not run.has("particles.xdmf"):
            fail(f"no particles.xdmf in run directory '{path}'")
        if not run.snapshots:
            fail(f"'{run.path('particles.xdmf')}' lists no snapshots")
        return run.snapshots[-1].file
    if not os.path.isfile(path):
        fail(f"no such file or directory: '{path}'")
    return path


def summary(snap):
    n = snap.n_particles
    print(f"file         {snap.path}")
    print(f"step         {snap.attrs.get('step', '?')}")
    print(f"time         {snap.attrs.get('time', '?')} s")
    print(f"particles    {n}")
    print("datasets")
    for name, shape, dtype in snap.datasets:
        note = "  (for ParaView)" if name in VIEWER_ONLY else ""
        print(f"  {name:<18} {str(shape):<12} {dtype}{note}")
    if n == 0:
        return

    def stat(label, values, unit=""):
        values = np.asarray(values, dtype=float)
        print(f"  {label:<24} min {values.min():<12.6g} mean {values.mean():<12.6g} "
              f"max {values.max():.6g} {unit}")

    f = snap.fields
    print("fields")
    ids = f["id"]
    unique = len(np.unique(ids))
    print(f"  {'id':<24} {ids.min()} .. {ids.max()}"
          + ("" if unique == len(ids) else f"  ({len(ids) - unique} DUPLICATES)"))
    if "position" in f:
        lo, hi = f["position"].min(axis=0), f["position"].max(axis=0)
        print(f"  {'bounding box':<24} [{lo[0]:.6g}, {hi[0]:.6g}] x [{lo[1]:.6g}, {hi[1]:.6g}]"
              f" x [{lo[2]:.6g}, {hi[2]:.6g}] m")
    if "radius" in f:
        stat("radius", f["radius"], "m")
    for name, unit in (("displacement", "m"), ("velocity", "m/s"), ("angular_velocity", "rad/s")):
        if name in f:
            stat(f"|{name}|", np.linalg.norm(f[name], axis=1), unit)
    for name, unit in (("stress", "Pa"), ("strain", "")):
        if name in f:
            for k, label in enumerate(snap.columns(name)):
                stat(label, f[name][:, k], unit)
    if "contacts" in f:
        stat("contacts", f["contacts"])
    if "broken_bonds" in f:
        b = f["broken_bonds"]
        print(f"  {'broken_bonds':<24} total {int(b.sum())}, "
              f"particles with any {int((b > 0).sum())}")


def export_csv(snap, out_path):
    """One row per particle, sorted by id (Snapshot sorts its arrays)."""
    header, columns = [], []
    for name, values in snap.fields.items():
        header += snap.columns(name)
        columns.append(values.reshape(len(values), 1) if values.ndim == 1 else values)
    try:
        with open(out_path, "w", newline="") as out:
            w = csv.writer(out)
            w.writerow(header)
            for i in range(len(snap)):
                row = []
                for values in columns:
                    for v in values[i]:
                        row.append(repr(float(v)) if values.dtype.kind == "f" else str(int(v)))
                w.writerow(row)
    except OSError as e:
        fail(f"cannot write '{out_path}': {e.strerror}")
    print(f"wrote {len(snap)} particles to {out_path}")


def main():
    parser = argparse.ArgumentParser(
        description="Print a summary of a ddem snapshot (attributes, datasets, field ranges) and "
        "optionally export its particles to CSV, one row per particle sorted by id.",
        epilog="example: read_snapshot.py runs/uniaxial/snapshots/snap_000001000.h5 --csv p.csv",
    )
    parser.add_argument("snapshot", metavar="SNAPSHOT",
                        help="a snap_*.h5 file, or a run directory (the last snapshot that its "
                             "particles.xdmf lists is read)")
    parser.add_argument("--csv", metavar="OUT.csv", help="export the particles to this CSV file")
    parser.add_argument("--quiet", action="store_true", help="do not print the summary")
    args = parser.parse_args()

    snap = read_snapshot(find_snapshot(args.snapshot))
    if not args.quiet:
        summary(snap)
    if args.csv:
        export_csv(snap, args.csv)


if __name__ == "__main__":
    main_guard(main)
