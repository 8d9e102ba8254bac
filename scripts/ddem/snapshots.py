"""Readers of a run's HDF5 output: the snapshot index particles.xdmf, one snapshot
(snapshots/snap_<step>.h5) with its arrays sorted by particle id, the bond failure log
broken_bonds.h5, and the particle files of `ddem generate`."""
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from .common import MissingOutput, fail

# Symmetric tensor components, in the order SymmetricTensors.components holds them (the order
# src/io/output.cpp writes the `stress` and `strain` datasets in, stated by their attribute
# `components`).
TENSOR_COMPONENTS = ("xx", "yy", "zz", "xy", "yz", "xz")
# Snapshot datasets that only repeat others for ParaView (Polyvertex); the stress and strain
# components for it, xdmf/stress_xx ..., are in the group xdmf/, which is not a field.
VIEWER_ONLY = ("connectivity", "xdmf")
# Order of Snapshot.fields; any other per-particle dataset follows in file order.
FIELD_ORDER = ["id", "position", "displacement", "velocity", "angular_velocity", "radius",
               "stress", "strain", "contacts", "broken_bonds"]


def _h5py():
    try:
        import h5py
    except ImportError:
        fail("h5py is needed to read HDF5 files (Debian: apt-get install python3-h5py)")
    return h5py


def _open_h5(path, what):
    h5py = _h5py()
    if not os.path.exists(path):
        raise MissingOutput(f"'{path}' does not exist")
    try:
        return h5py.File(path, "r")
    except OSError as e:
        fail(f"cannot open {what} '{path}' as HDF5: {e}")


def _text_attr(obj, name):
    v = obj.attrs.get(name)
    return v.decode() if isinstance(v, bytes) else (None if v is None else str(v))


@dataclass(frozen=True)
class SnapshotEntry:
    """One step of particles.xdmf: its position in the index, grid name, simulated time (s),
    particle count and the HDF5 file (absolute path) that its data items reference."""
    index: int
    name: str
    time: float
    n_particles: int
    file: str


def read_snapshot_index(xdmf_path):
    """The snapshots that particles.xdmf lists, in its order (increasing time). Only the index
    tells which files belong to the run: snapshots/ may hold files of an earlier run into the
    same directory."""
    try:
        root = ET.parse(xdmf_path).getroot()
    except FileNotFoundError:
        raise MissingOutput(f"'{xdmf_path}' does not exist") from None
    except OSError as e:
        fail(f"cannot read '{xdmf_path}': {e.strerror}")
    except ET.ParseError as e:
        fail(f"'{xdmf_path}' is not an XDMF (XML) file: {e}")
    series = root.find("Domain/Grid[@CollectionType='Temporal']")
    if series is None:
        fail(f"'{xdmf_path}': no temporal collection (Domain/Grid CollectionType='Temporal')")
    base = os.path.dirname(os.path.abspath(xdmf_path))
    entries = []
    for k, grid in enumerate(series.findall("Grid")):
        name = grid.get("Name", f"grid{k}")
        time = grid.find("Time")
        files = {item.text.strip().rsplit(":/", 1)[0] for item in grid.iter("DataItem")
                 if item.get("Format") == "HDF" and item.text and ":/" in item.text}
        topology = grid.find("Topology")
        if time is None or len(files) != 1 or topology is None:
            fail(f"'{xdmf_path}': grid '{name}' needs a Time, a Topology and data items in one "
                 f"HDF5 file (found {len(files)} files)")
        try:
            entries.append(SnapshotEntry(k, name, float(time.get("Value")),
                                         int(topology.get("NumberOfElements")),
                                         os.path.join(base, files.pop())))
        except (TypeError, ValueError):
            fail(f"'{xdmf_path}': grid '{name}' has a bad Time Value or NumberOfElements")
    return entries


class SymmetricTensors:
    """n symmetric 3x3 tensors (stress in Pa, strain dimensionless): the component arrays
    .xx .yy .zz .xy .yz .xz (shape (n,)), .components (n, 6) in TENSOR_COMPONENTS order."""

    def __init__(self, components):
        self.components = np.asarray(components, dtype=float).reshape(-1, 6)

    def __getattr__(self, name):
        if name in TENSOR_COMPONENTS:
            return self.components[:, TENSOR_COMPONENTS.index(name)]
        raise AttributeError(name)

    def __len__(self):
        return len(self.components)

    def matrices(self):
        """The tensors as an (n, 3, 3) array."""
        c = self.components
        row = lambda a, b, d: np.stack([a, b, d], axis=-1)
        return np.stack([row(c[:, 0], c[:, 3], c[:, 5]), row(c[:, 3], c[:, 1], c[:, 4]),
                         row(c[:, 5], c[:, 4], c[:, 2])], axis=-2)


class Snapshot:
    """One snapshot, every per-particle array sorted by particle id. Attributes: path, time (s),
    step, n_particles, attrs (the file's attributes), datasets [(name, shape, dtype)] of every
    dataset in file order, fields {name: array} of the per-particle datasets (FIELD_ORDER first;
    tensors as (n, 6) in TENSOR_COMPONENTS order); and id, position, displacement (m), velocity
    (m/s), angular_velocity (rad/s), radius (m), contacts, broken_bonds, stress (Pa) and strain
    (SymmetricTensors) where the file has them."""

    def __init__(self, path):
        self.path = path
        with _open_h5(path, "snapshot") as f:
            if "id" not in f:
                fail(f"'{path}' is not a ddem snapshot (no 'id' dataset)")
            self.attrs = {k: (v.item() if hasattr(v, "item") else v) for k, v in f.attrs.items()}
            self.datasets = [(k, f[k].shape, str(f[k].dtype)) for k in f.keys()
                             if hasattr(f[k], "shape")]
            ids = f["id"][...]
            order = np.argsort(ids, kind="stable")
            n = len(ids)
            names = [k for k in f.keys() if k not in VIEWER_ONLY and hasattr(f[k], "shape")
                     and f[k].ndim in (1, 2) and f[k].shape[0] == n]
            names.sort(key=lambda k: FIELD_ORDER.index(k) if k in FIELD_ORDER
                       else len(FIELD_ORDER))
            self.fields, self._labels = {}, {}
            for k in names:
                values = f[k][...][order]
                labels = self._component_labels(f[k])
                if labels is not None and sorted(labels) == sorted(TENSOR_COMPONENTS):
                    values = values[:, [labels.index(c) for c in TENSOR_COMPONENTS]]
                    labels = list(TENSOR_COMPONENTS)
                self.fields[k], self._labels[k] = values, labels
        self.time = float(self.attrs.get("time", float("nan")))
        self.step = int(self.attrs["step"]) if "step" in self.attrs else None
        self.n_particles = int(self.attrs.get("n_particles", n))

    @staticmethod
    def _component_labels(dset):
        if dset.ndim == 1:
            return None
        cols = dset.shape[1]
        order = _text_attr(dset, "components")
        if order:
            return order.split()
        if cols == 3:
            return list("xyz")
        return list(TENSOR_COMPONENTS) if cols == 6 else [str(k) for k in range(cols)]

    def columns(self, name):
        """Column names of field `name` in a flat table: name, or name_<component>."""
        labels = self._labels[name]
        return [name] if labels is None else [f"{name}_{c}" for c in labels]

    def __getattr__(self, name):
        fields = self.__dict__.get("fields", {})
        if name in ("stress", "strain") and name in fields:
            return SymmetricTensors(fields[name])
        if name in fields:
            return fields[name]
        raise AttributeError(name)

    def __len__(self):
        return len(self.fields["id"])


def read_snapshot(path):
    """One snapshot file (see Snapshot)."""
    return Snapshot(path)


class BrokenBonds:
    """broken_bonds.h5 (src/io/broken_bonds.cpp): M events sorted by step, then id_a, id_b, as
    arrays step, id_a, id_b (id_a < id_b), time (s), point (M, 3; contact point, m), normal
    (M, 3; unit, from a to b), normal_force (N, compression positive), shear_force (N), mode
    (1 tensile, 2 shear, 3 both); frames frame_step, frame_time (s), frame_count: frame k shows
    the first frame_count[k] events."""

    EVENT_DATASETS = ("step", "id_a", "id_b", "time", "point", "normal", "normal_force",
                      "shear_force", "mode")

    def __init__(self, path):
        self.path = path
        with _open_h5(path, "bond failure log") as f:
            missing = [k for k in self.EVENT_DATASETS + ("frames/step", "frames/time",
                                                         "frames/count") if k not in f]
            if missing:
                fail(f"'{path}' is not a ddem bond failure log (no {', '.join(missing)})")
            for k in self.EVENT_DATASETS:
                setattr(self, k, f[k][...])
            self.frame_step = f["frames/step"][...]
            self.frame_time = f["frames/time"][...]
            self.frame_count = f["frames/count"][...]
            self.n_events = int(f.attrs.get("n_events", len(self.step)))
            self.mode_meaning = _text_attr(f, "mode_meaning")

    def __len__(self):
        return len(self.step)


def read_broken_bonds(path):
    """The bond failure log (see BrokenBonds)."""
    return BrokenBonds(path)


def read_particle_file(path):
    """A particle file of `ddem generate` (.h5/.hdf5, or .csv with columns x, y, z, r):
    {"radius": (n,) m, "z": (n,) m}."""
    if path.endswith((".h5", ".hdf5")):
        with _open_h5(path, "particle file") as f:
            if "radius" not in f:
                fail(f"'{path}' is not a particle file (no 'radius' dataset)")
            r = np.asarray(f["radius"][...], dtype=float)
            z = (np.asarray(f["position"][...], dtype=float)[:, 2] if "position" in f
                 else np.asarray(f["z"][...], dtype=float))
        return {"radius": r, "z": z}
    rs, zs = [], []
    try:
        with open(path) as f:
            for line in f:
                s = line.strip()
                if not s or s.startswith("#"):
                    continue
                cells = s.split(",")
                try:
                    z, r = float(cells[2]), float(cells[3])
                except (ValueError, IndexError):
                    if not rs:
                        continue  # header
                    fail(f"{path}: cannot read the line '{s}'")
                zs.append(z)
                rs.append(r)
    except FileNotFoundError:
        raise MissingOutput(f"'{path}' does not exist") from None
    except OSError as e:
        fail(f"cannot read '{path}': {e.strerror}")
    if not rs:
        fail(f"{path}: no particles")
    return {"radius": np.array(rs), "z": np.array(zs)}
