"""ParaView reads ddem's XDMF output right (issue 14): a small bonded-lattice run with bond
breakage (tests/viz/bonded_lattice.yaml, 2 ranks) and one with no break, opened with pvpython
(under xvfb-run -a: Debian's build needs a display) with the Xdmf3 readers (Xdmf3ReaderS,
Xdmf3ReaderT) and the legacy XDMFReader. Checked against the HDF5 files: the time steps, the
point count at every time, one particle's stress_zz, one broken bond's normal force; the run
with no break opens in every reader without a crash. Exits 77 (CTest SKIP_RETURN_CODE) if
pvpython or xvfb-run is absent.

    test_paraview.py --ddem PATH --mpiexec PATH --source DIR --work DIR
"""
import argparse
import glob
import json
import os
import shutil
import subprocess
import sys
import unittest

SKIP = 77
READERS = ("Xdmf3ReaderS", "Xdmf3ReaderT", "XDMFReader")
ARGS = None


def mpirun_env():
    return dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")


def run_ddem(out, *sets):
    scenario = os.path.join(ARGS.source, "tests", "viz", "bonded_lattice.yaml")
    cmd = [ARGS.mpiexec, "-n", "2", "--oversubscribe", ARGS.ddem, "run", scenario, "--quiet",
           "--set", "output.directory=" + out]
    for s in sets:
        cmd += ["--set", s]
    shutil.rmtree(out, ignore_errors=True)
    p = subprocess.run(cmd, env=mpirun_env(), capture_output=True, text=True, timeout=120)
    if p.returncode != 0:
        raise RuntimeError(f"ddem failed ({p.returncode}):\n{p.stdout}\n{p.stderr}")


def paraview(out_json, files):
    """What each reader shows of each file (tests/viz/pv_read.py), or the failure's output."""
    args = []
    for f in files:
        for r in READERS:
            args += [r, f]
    cmd = ["xvfb-run", "-a", "pvpython", os.path.join(ARGS.source, "tests", "viz", "pv_read.py"),
           out_json] + args
    if os.path.exists(out_json):
        os.remove(out_json)
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    if p.returncode != 0 or not os.path.exists(out_json):
        tail = "\n".join((p.stdout + p.stderr).splitlines()[-40:])
        raise AssertionError(f"pvpython exited with {p.returncode}:\n{tail}")
    with open(out_json) as f:
        return json.load(f)


def snapshots_of(run_dir):
    """(time, n_particles, path) of every snapshot, by step."""
    import h5py
    out = []
    for path in sorted(glob.glob(os.path.join(run_dir, "snapshots", "snap_*.h5"))):
        with h5py.File(path, "r") as f:
            out.append((float(f.attrs["time"]), int(f.attrs["n_particles"]), path))
    return out


class ParaView(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.broken = os.path.join(ARGS.work, "broken")
        cls.intact = os.path.join(ARGS.work, "intact")
        os.makedirs(ARGS.work, exist_ok=True)
        run_ddem(cls.broken)
        run_ddem(cls.intact, "material.bond.normal_strength=1e12",
                 "material.bond.shear_strength=1e12", "time.end=5e-6")
        cls.seen = paraview(os.path.join(ARGS.work, "broken.json"),
                            [os.path.join(cls.broken, f)
                             for f in ("particles.xdmf", "broken_bonds.xdmf")])

    def view(self, reader, run_dir, name):
        return self.seen[f"{reader} {os.path.join(run_dir, name)}"]

    def test_particles(self):
        import h5py
        import numpy as np
        snaps = snapshots_of(self.broken)
        self.assertGreater(len(snaps), 3)
        with h5py.File(snaps[-1][2], "r") as f:
            ids, stress = f["id"][...], f["stress"][...]
            order = f["stress"].attrs["components"]
        order = (order.decode() if isinstance(order, bytes) else str(order)).split()
        zz = stress[:, order.index("zz")]
        row = int(np.argmax(np.abs(zz)))  # the particle with the largest |stress_zz|
        pid, expected = int(ids[row]), float(zz[row])
        self.assertNotEqual(expected, 0.0)
        # Its xz differs from its zz: a reader that mislabels the components fails.
        self.assertNotEqual(expected, float(stress[row, order.index("xz")]))
        for reader in READERS:
            with self.subTest(reader=reader):
                v = self.view(reader, self.broken, "particles.xdmf")
                self.assertEqual(v["times"], [t for t, _, _ in snaps])
                self.assertEqual(v["points"], [n for _, n, _ in snaps])
                for c in ("xx", "yy", "zz", "xy", "yz", "xz"):
                    self.assertIn("stress_" + c, v["arrays"])
                    self.assertIn("strain_" + c, v["arrays"])
                k = v["last"]["id"].index(pid)
                self.assertEqual(v["last"]["stress_zz"][k], expected)

    def test_broken_bonds(self):
        import h5py
        import numpy as np
        with h5py.File(os.path.join(self.broken, "broken_bonds.h5"), "r") as f:
            times, counts = list(f["frames/time"][...]), list(f["frames/count"][...])
            point, fn = f["point"][...], f["normal_force"][...]
        self.assertEqual(counts[0], 0, "the first frame (t = 0) has no break")
        self.assertGreater(counts[-1], 10, "the run should break bonds")
        self.assertEqual(times, [t for t, _, _ in snapshots_of(self.broken)])
        k = int(np.argmax(np.abs(fn)))  # the break with the largest |normal force|
        for reader in READERS:
            with self.subTest(reader=reader):
                v = self.view(reader, self.broken, "broken_bonds.xdmf")
                self.assertEqual(v["times"], times, "every frame, the empty ones too")
                self.assertEqual(v["points"], counts)
                for a in ("mode", "time", "normal", "normal_force", "shear_force"):
                    self.assertIn(a, v["arrays"])
                self.assertEqual(len(v["last"]["points"]), len(fn))
                j = v["last"]["points"].index([float(x) for x in point[k]])
                self.assertEqual(v["last"]["normal_force"][j], float(fn[k]))

    def test_run_without_breaks_opens(self):
        import h5py
        with h5py.File(os.path.join(self.intact, "broken_bonds.h5"), "r") as f:
            self.assertEqual(len(f["step"]), 0)
            times = list(f["frames/time"][...])
        self.assertGreater(len(times), 1)
        seen = paraview(os.path.join(ARGS.work, "intact.json"),
                        [os.path.join(self.intact, f)
                         for f in ("broken_bonds.xdmf", "particles.xdmf")])
        for reader in READERS:
            with self.subTest(reader=reader):
                v = seen[f"{reader} {os.path.join(self.intact, 'broken_bonds.xdmf')}"]
                self.assertEqual(v["times"], times)
                self.assertEqual(v["points"], [0] * len(times))
                p = seen[f"{reader} {os.path.join(self.intact, 'particles.xdmf')}"]
                self.assertEqual(p["points"], [n for _, n, _ in snapshots_of(self.intact)])


def main():
    global ARGS
    ap = argparse.ArgumentParser()
    for a in ("--ddem", "--mpiexec", "--source", "--work"):
        ap.add_argument(a, required=True)
    ARGS, rest = ap.parse_known_args()
    missing = [t for t in ("pvpython", "xvfb-run") if shutil.which(t) is None]
    if missing:
        print(f"SKIP: {' and '.join(missing)} not found; install python3-paraview and xvfb "
              "(scripts/install-deps.sh) to run this test")
        sys.exit(SKIP)
    ARGS.work = os.path.abspath(ARGS.work)
    unittest.main(module=sys.modules[__name__], argv=[sys.argv[0]] + rest, verbosity=2)


if __name__ == "__main__":
    main()
