#!/usr/bin/python3
"""Summarise a ddem snapshot (snapshots/snap_<step>.h5) and optionally export it to CSV."""
import argparse
import csv
import glob
import os
import sys

PROG = os.path.basename(sys.argv[0])
VOIGT = ["xx", "yy", "zz", "xy", "yz", "xz"]
# Datasets that only repeat others for ParaView; left out of summaries and exports.
VIEWER_ONLY = {"connectivity", "stress_xdmf", "strain_xdmf"}
# Export column order; any other per-particle dataset follows in file order.
PREFERRED = ["id", "position", "displacement", "velocity", "angular_velocity", "radius",
             "stress", "strain", "contacts", "broken_bonds"]


def fail(message):
    sys.exit(f"{PROG}: error: {message}")


def find_snapshot(path):
    """A snapshot file as given, or the latest snapshot of a run directory."""
    if os.path.isdir(path):
        files = sorted(glob.glob(os.path.join(path, "snapshots", "snap_*.h5")))
        if not files:
            fail(f"no snapshots/snap_*.h5 in run directory '{path}'")
        return files[-1]
    if not os.path.isfile(path):
        fail(f"no such file or directory: '{path}'")
    return path


def component_names(name, dset):
    """CSV column names of a per-particle dataset (one per component)."""
    if dset.ndim == 1:
        return [name]
    n = dset.shape[1]
    if n == 3:
        return [f"{name}_{c}" for c in "xyz"]
    order = dset.attrs.get("components")
    if isinstance(order, bytes):
        order = order.decode()
    labels = order.split() if order else (VOIGT if n == 6 else [str(k) for k in range(n)])
    return [f"{name}_{c}" for c in labels]


def particle_datasets(f, n):
    """Names of the datasets with one row per particle, in export order."""
    names = [k for k in f.keys()
             if k not in VIEWER_ONLY and hasattr(f[k], "shape") and f[k].ndim in (1, 2)
             and f[k].shape[0] == n]
    return sorted(names, key=lambda k: (PREFERRED.index(k) if k in PREFERRED else len(PREFERRED)))


def summary(path, f, np):
    attrs = {k: (v.item() if hasattr(v, "item") else v) for k, v in f.attrs.items()}
    n = int(attrs.get("n_particles", f["id"].shape[0] if "id" in f else 0))
    print(f"file         {path}")
    print(f"step         {attrs.get('step', '?')}")
    print(f"time         {attrs.get('time', '?')} s")
    print(f"particles    {n}")
    print("datasets")
    for k in f.keys():
        d = f[k]
        if hasattr(d, "shape"):
            note = "  (for ParaView)" if k in VIEWER_ONLY else ""
            print(f"  {k:<18} {str(d.shape):<12} {d.dtype}{note}")
    if n == 0:
        return

    def stat(label, values, unit=""):
        values = np.asarray(values, dtype=float)
        print(f"  {label:<24} min {values.min():<12.6g} mean {values.mean():<12.6g} "
              f"max {values.max():.6g} {unit}")

    print("fields")
    if "id" in f:
        ids = f["id"][...]
        unique = len(np.unique(ids))
        print(f"  {'id':<24} {ids.min()} .. {ids.max()}"
              + ("" if unique == n else f"  ({n - unique} DUPLICATES)"))
    if "position" in f:
        x = f["position"][...]
        lo, hi = x.min(axis=0), x.max(axis=0)
        print(f"  {'bounding box':<24} [{lo[0]:.6g}, {hi[0]:.6g}] x [{lo[1]:.6g}, {hi[1]:.6g}]"
              f" x [{lo[2]:.6g}, {hi[2]:.6g}] m")
    if "radius" in f:
        stat("radius", f["radius"][...], "m")
    for name, unit in (("displacement", "m"), ("velocity", "m/s"), ("angular_velocity", "rad/s")):
        if name in f:
            stat(f"|{name}|", np.linalg.norm(f[name][...], axis=1), unit)
    for name, unit in (("stress", "Pa"), ("strain", "")):
        if name in f:
            labels = component_names(name, f[name])
            values = f[name][...]
            for k, label in enumerate(labels):
                stat(label, values[:, k], unit)
    if "contacts" in f:
        stat("contacts", f["contacts"][...])
    if "broken_bonds" in f:
        b = f["broken_bonds"][...]
        print(f"  {'broken_bonds':<24} total {int(b.sum())}, "
              f"particles with any {int((b > 0).sum())}")


def export_csv(f, out_path, np):
    n = f["id"].shape[0] if "id" in f else 0
    names = particle_datasets(f, n)
    header, columns = [], []
    for name in names:
        values = f[name][...]
        values = values.reshape(n, 1) if values.ndim == 1 else values
        header += component_names(name, f[name])
        columns.append(values)
    order = np.argsort(f["id"][...], kind="stable") if n else []
    try:
        with open(out_path, "w", newline="") as out:
            w = csv.writer(out)
            w.writerow(header)
            for i in order:
                row = []
                for values in columns:
                    for v in values[i]:
                        row.append(repr(float(v)) if values.dtype.kind == "f" else str(int(v)))
                w.writerow(row)
    except OSError as e:
        fail(f"cannot write '{out_path}': {e.strerror}")
    print(f"wrote {n} particles to {out_path}")


def main():
    parser = argparse.ArgumentParser(
        description="Print a summary of a ddem snapshot (attributes, datasets, field ranges) and "
        "optionally export its particles to CSV, one row per particle sorted by id.",
        epilog="example: read_snapshot.py runs/uniaxial/snapshots/snap_000001000.h5 --csv p.csv",
    )
    parser.add_argument("snapshot", metavar="SNAPSHOT",
                        help="a snap_*.h5 file, or a run directory (its latest snapshot is read)")
    parser.add_argument("--csv", metavar="OUT.csv", help="export the particles to this CSV file")
    parser.add_argument("--quiet", action="store_true", help="do not print the summary")
    args = parser.parse_args()

    path = find_snapshot(args.snapshot)
    try:
        import h5py
        import numpy as np
    except ImportError as e:
        fail(f"{e.name} is needed (Debian: apt-get install python3-h5py)")
    try:
        f = h5py.File(path, "r")
    except OSError as e:
        fail(f"cannot open '{path}' as HDF5: {e}")
    with f:
        if "id" not in f:
            fail(f"'{path}' is not a ddem snapshot (no 'id' dataset)")
        if not args.quiet:
            summary(path, f, np)
        if args.csv:
            export_csv(f, args.csv, np)


if __name__ == "__main__":
    main()
