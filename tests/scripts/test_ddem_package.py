#!/usr/bin/python3
"""The Python package scripts/ddem against the files of real run directories: a small bonded
lattice compressed between two plates (36 particles, bonds that break, macro.csv, snapshots)
run on 2 ranks, run again into the same directory with a shorter end time (snapshots/ then
holds files the index does not list), and run on 1 rank into another directory. Every reader is
checked against the raw CSV, XDMF and HDF5 files; also the missing-file cases, main_guard's
exit statuses, and that the scripts hold no CSV/HDF5 parsing or helpers of their own.

usage: test_ddem_package.py --ddem PATH --mpiexec PATH --source DIR --work DIR
"""
import csv
import glob
import os
import re
import shutil
import subprocess
import sys
import unittest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "cli"))
import cli_common  # noqa: E402

ARGS = None
ddem = None  # the package, imported from --source once the arguments are parsed

SCENARIO = """\
title: ddem package test
specimen:
  lattice: {type: simple_cubic, counts: [3, 3, 4], radius: 1.0e-3}
material: {density: 7800, kn: 1.0e8, kt_over_kn: 0.2, xi_n: 0.3, xi_t: 0.3, friction: 0.5,
           deformable: true, E_p: 2.0e11, nu_p: 0.3,
           bond: {enabled: true, gap_tolerance: 0.05, normal_strength: 5.0, shear_strength: 5.0}}
walls:
  - {name: base, point: [0, 0, -1.0e-3], normal: [0, 0, 1], kn: 1.0e9}
  - {name: plate, point: [0, 0, 7.0e-3], normal: [0, 0, -1], velocity: [0, 0, -1.0], kn: 1.0e9}
macro: {plate: plate, base: base, axis: z, cylinder: auto, every: 20}
time: {end: 1.0e-4}
output: {directory: unused, snapshot_every: 50, progress: false}
"""
SCRIPTS = ["compare_schemes.py", "micro_macro_sweep.py", "plot_failure.py", "plot_series.py",
           "read_snapshot.py", "stability_map.py", "strong_scaling.py", "weak_scaling.py"]


def run_ddem(out_dir, end, ranks, extra=()):
    """ddem run SCENARIO into out_dir up to t = end (s); asserts exit status 0."""
    path = os.path.join(ARGS.work, "scenario.yaml")
    with open(path, "w") as f:
        f.write(SCENARIO)
    cmd = [ARGS.mpiexec, "-n", str(ranks), "--oversubscribe", ARGS.ddem, "run", path, "--quiet",
           "--set", f"time.end={end}", "--set", f"output.directory={out_dir}"] + list(extra)
    p = subprocess.run(cmd, capture_output=True, text=True, env=cli_common.mpirun_env(),
                       timeout=300)
    assert p.returncode == 0, p.stdout + p.stderr


def csv_lines(path):
    with open(path, newline="") as f:
        return [r for r in csv.reader(f) if r]


def xdmf_grids(run_dir):
    """(Time Value, HDF5 file) of each step grid of particles.xdmf, read as plain text."""
    with open(os.path.join(run_dir, "particles.xdmf")) as f:
        text = f.read()
    grids = re.findall(r'<Grid Name="[^"]*" GridType="Uniform">(.*?)</Grid>', text, re.S)
    return [(float(re.search(r'<Time Value="([^"]+)"', g).group(1)),
             re.search(r">([^<>]+\.h5):/position<", g).group(1)) for g in grids]


class Package(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        global ddem
        sys.path.insert(0, os.path.join(ARGS.source, "scripts"))
        import ddem as package
        ddem = package
        cls.a = os.path.join(ARGS.work, "run_a")
        cls.b = os.path.join(ARGS.work, "run_b")
        for d in (cls.a, cls.b):
            shutil.rmtree(d, ignore_errors=True)
        # 2 ranks, then again into the same directory, shorter, with --overwrite (which removes
        # the first run's files); the first run's last snapshot, put back, lies in snapshots/
        # past the second's end but is not in the index.
        run_ddem(cls.a, 6.0e-6, 2)
        cls.stray = sorted(glob.glob(os.path.join(cls.a, "snapshots", "snap_*.h5")))[-1]
        with open(cls.stray, "rb") as f:
            stray = f.read()
        run_ddem(cls.a, 3.0e-6, 2, ["--overwrite"])
        assert not os.path.exists(cls.stray), "--overwrite kept the first run's snapshot"
        with open(cls.stray, "wb") as f:
            f.write(stray)
        run_ddem(cls.b, 2.0e-6, 1)
        cls.run_a = ddem.Run(cls.a)

    def test_series_against_csv(self):
        rows = csv_lines(os.path.join(self.a, "series.csv"))
        s = self.run_a.series
        self.assertEqual(s.names, rows[0])
        self.assertEqual(len(s), len(rows) - 1)
        for col in ("time", "step", "bonds_broken", "plate_fz"):
            k = rows[0].index(col)
            self.assertEqual(s[col][-1], float(rows[-1][k]), col)
            self.assertEqual(s[col][7], float(rows[8][k]), col)
        self.assertLessEqual(s["time"][-1], 3.0e-6 * (1 + 1e-9) + 2e-8)
        self.assertEqual(s.row(-1)["step"], s["step"][-1])
        self.assertIsNone(s.incomplete_line)

    def test_incomplete_last_line_is_left_out(self):
        with open(os.path.join(self.a, "series.csv")) as f:
            text = f.read()
        cut = os.path.join(ARGS.work, "cut_series.csv")
        with open(cut, "w") as f:
            f.write(text[:text.rstrip("\n").rfind(",")])
        t = ddem.read_series(cut)
        self.assertEqual(len(t), len(self.run_a.series) - 1)
        self.assertEqual(t.incomplete_line, len(self.run_a.series) + 1)

    def test_macro_against_csv(self):
        rows = csv_lines(os.path.join(self.a, "macro.csv"))
        m = self.run_a.macro
        self.assertEqual(len(m), len(rows) - 1)
        k = rows[0].index("force_plate")
        self.assertEqual(m["force_plate"][-1], float(rows[-1][k]))
        self.assertGreater(m["force_plate"][-1], 0)

    def test_timings_and_summary(self):
        rows = csv_lines(os.path.join(self.a, "timings.csv"))
        t = self.run_a.timings
        self.assertEqual(t["ranks"], 2)
        self.assertEqual(t["particles"], 36)
        for name, text in zip(rows[0], rows[1]):
            self.assertEqual(t[name], float(text), name)
        self.assertEqual(set(ddem.TIMING_PHASES) - set(t), set())
        s = self.run_a.summary
        last = self.run_a.series.row(-1)
        self.assertEqual(s.final_step, int(last["step"]))
        self.assertEqual(s.steps, t["steps"])
        self.assertEqual(s.bonds_broken, int(last["bonds_broken"]))
        self.assertEqual(s.bonds_intact, int(last["bonds_intact"]))
        self.assertEqual(set(s.phase_seconds), set(ddem.TIMING_PHASES))
        self.assertIn("bonds intact", s.text)
        # Set-up time and peak RSS per rank: in timings.csv and, rounded, in summary.txt.
        for name in ddem.TIMING_RESOURCES:
            self.assertGreater(t[name], 0, name)
            self.assertAlmostEqual(getattr(s, name), t[name], delta=0.051 + 0.005 * t[name],
                                   msg=name)
        self.assertLessEqual(t["peak_rss_mb_min"], t["peak_rss_mb_mean"])
        self.assertLessEqual(t["peak_rss_mb_mean"], t["peak_rss_mb_max"])

    def test_scenario(self):
        sc = self.run_a.scenario
        self.assertEqual(sc["material"]["kn"], 1.0e8)  # written as 1e+08: a float, not text
        self.assertIsInstance(sc["material"]["E_p"], float)
        self.assertEqual(float(sc["time"]["end"]), 3.0e-6)
        self.assertEqual([w["name"] for w in sc["walls"]], ["base", "plate"])

    def test_snapshot_index_is_the_xdmf(self):
        grids = xdmf_grids(self.a)
        snaps = self.run_a.snapshots
        on_disk = glob.glob(os.path.join(self.a, "snapshots", "snap_*.h5"))
        self.assertEqual(len(snaps), len(grids))
        self.assertIn(self.stray, on_disk)
        self.assertEqual(len(snaps) + 1, len(on_disk))  # a glob would mix in the stray file
        for entry, (time, rel) in zip(snaps, grids):
            self.assertEqual(entry.time, time)
            self.assertEqual(entry.file, os.path.join(self.a, rel))
            self.assertEqual(entry.n_particles, 36)
        last = self.run_a.snapshot(-1)
        self.assertEqual(last.step, int(self.run_a.series["step"][-1]))
        self.assertEqual(last.time, snaps[-1].time)

    def test_snapshot_sorted_with_named_tensor_components(self):
        import h5py
        import numpy as np
        i = len(self.run_a.snapshots) // 2
        snap = self.run_a.snapshot(i)
        self.assertTrue(np.array_equal(snap.id, np.arange(36)))
        with h5py.File(self.run_a.snapshots[i].file, "r") as f:
            raw_id = f["id"][...]
            raw_stress, raw_strain = f["stress"][...], f["strain"][...]
            order = f["stress"].attrs["components"]
            order = (order.decode() if isinstance(order, bytes) else str(order)).split()
            viewer = {c: f["xdmf/stress_" + c][...] for c in ("zz", "xz")}  # for ParaView
            raw_position = f["position"][...]
        self.assertEqual(order, ["xx", "yy", "zz", "xy", "yz", "xz"])
        loaded = np.abs(raw_stress[:, order.index("zz")])
        pid = int(raw_id[int(np.argmax(loaded))])  # the particle with the largest |stress_zz|
        row = int(np.flatnonzero(raw_id == pid)[0])
        self.assertNotEqual(snap.stress.zz[pid], 0.0)
        self.assertEqual(snap.stress.zz[pid], raw_stress[row, 2])
        self.assertEqual(snap.stress.zz[pid], viewer["zz"][row])
        for k, c in enumerate(order):
            self.assertEqual(getattr(snap.stress, c)[pid], raw_stress[row, k], c)
            self.assertEqual(getattr(snap.strain, c)[pid], raw_strain[row, k], c)
        self.assertEqual(snap.stress.xz[pid], viewer["xz"][row])
        self.assertEqual(snap.stress.matrices()[pid, 0, 2], raw_stress[row, 5])
        self.assertTrue(np.array_equal(snap.position[pid], raw_position[row]))
        self.assertEqual(snap.columns("stress")[2], "stress_zz")
        self.assertNotIn("xdmf", snap.fields)
        self.assertNotIn("xdmf/stress_zz", snap.fields)

    def test_broken_bonds_against_h5(self):
        import h5py
        import numpy as np
        b = self.run_a.broken_bonds
        with h5py.File(os.path.join(self.a, "broken_bonds.h5"), "r") as f:
            n = int(f.attrs["n_events"])
            raw_fn = f["normal_force"][...]
            raw_point = f["point"][...]
        self.assertGreater(len(b), 0)
        self.assertEqual(len(b), n)
        self.assertEqual(len(b), self.run_a.summary.bonds_broken)
        self.assertTrue(np.array_equal(b.normal_force, raw_fn))
        self.assertEqual(b.point.shape, (n, 3))
        self.assertTrue(np.array_equal(b.point, raw_point))
        self.assertTrue(np.all(b.id_a < b.id_b))
        self.assertEqual(list(zip(b.step, b.id_a, b.id_b)),
                         sorted(zip(b.step, b.id_a, b.id_b)))
        self.assertTrue(set(b.mode.tolist()) <= {1, 2, 3})
        self.assertEqual(int(b.frame_count[-1]), n)
        self.assertEqual(len(b.frame_step), len(self.run_a.snapshots))

    def test_second_directory_is_its_own_run(self):
        import numpy as np
        other = ddem.Run(self.b)
        self.assertEqual(other.timings["ranks"], 1)
        self.assertLess(other.series["time"][-1], self.run_a.series["time"][-1])
        self.assertEqual(len(other.snapshots), len(xdmf_grids(self.b)))
        # The same initial state on 1 and 2 ranks, once both are sorted by id.
        s1, s2 = other.snapshot(0), self.run_a.snapshot(0)
        self.assertEqual(s1.step, 0)
        self.assertTrue(np.array_equal(s1.id, s2.id))
        self.assertTrue(np.allclose(s1.position, s2.position, rtol=0, atol=1e-15))
        self.assertEqual(len(self.run_a.series), len(csv_lines(os.path.join(self.a,
                                                                          "series.csv"))) - 1)

    def test_missing_files(self):
        empty = os.path.join(ARGS.work, "empty")
        os.makedirs(empty, exist_ok=True)
        r = ddem.Run(empty)
        for name in ("series", "timings", "macro", "summary", "scenario", "broken_bonds"):
            self.assertIsNone(getattr(r, name), name)
        self.assertEqual(r.snapshots, [])
        with self.assertRaises(ddem.Failure):
            r.snapshot(0)
        with self.assertRaises(ddem.Failure):
            self.run_a.snapshot(len(self.run_a.snapshots))
        with self.assertRaises(ddem.Failure):
            ddem.read_series(os.path.join(self.a, "timings.csv"))  # not a series

    def test_main_guard_exit_statuses(self):
        scripts = os.path.join(ARGS.source, "scripts")
        cases = [("fail('no such thing')", 2, "error: no such thing"),
                 ("(_ for _ in ()).throw(KeyboardInterrupt)", 130, "interrupted"),
                 ("0", 0, ""), ("3", 3, "")]
        for body, code, message in cases:
            prog = (f"import sys; sys.path.insert(0, {scripts!r}); "
                    f"from ddem import fail, main_guard; main_guard(lambda: {body})")
            p = subprocess.run(["/usr/bin/python3", "-c", prog], capture_output=True, text=True)
            self.assertEqual(p.returncode, code, p.stderr)
            self.assertIn(message, p.stderr)
            self.assertNotIn("Traceback", p.stderr)

    def test_plot_failure(self):
        import h5py
        import numpy as np
        sys.path.insert(0, os.path.join(ARGS.source, "scripts"))
        import plot_failure
        b = self.run_a.broken_bonds
        with h5py.File(os.path.join(self.a, "broken_bonds.h5"), "r") as f:
            y, t = f["point"][:, 1], f["time"][...]
        yc, slab, until = float(np.median(y)), 1.0e-3, float(np.median(t))
        expect = [k for k in range(len(y)) if abs(y[k] - yc) <= 0.5 * slab and t[k] <= until]
        self.assertGreater(len(expect), 0)
        self.assertLess(len(expect), len(y))
        self.assertEqual(plot_failure.select(b, yc, slab, until).tolist(), expect)
        script = os.path.join(ARGS.source, "scripts", "plot_failure.py")
        out = os.path.join(ARGS.work, "failure.png")
        if os.path.exists(out):
            os.remove(out)
        p = subprocess.run(["/usr/bin/python3", script, self.a, self.b, "--label", "a, 2 ranks",
                            "--label", "b",
                            "--time", f"{until},1", "--out", out],
                           capture_output=True, text=True, timeout=120)
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertGreater(os.path.getsize(out), 1000)
        for bad, message in ((["--time", "1,2,3"], "--time: expected 1 or 2 values"),
                             (["--label", "a"], "--label: expected 2 labels"),
                             (["--slab", "-1"], "--slab: expected a positive thickness")):
            p = subprocess.run(["/usr/bin/python3", script, self.a, self.b, "--out", out] + bad,
                               capture_output=True, text=True, timeout=120)
            self.assertNotEqual(p.returncode, 0, bad)
            self.assertIn(message, p.stderr, bad)
        p = subprocess.run(["/usr/bin/python3", script, ARGS.work, "--out", out],
                           capture_output=True, text=True, timeout=120)
        self.assertNotEqual(p.returncode, 0)
        self.assertIn("no broken_bonds.h5", p.stderr)

    def test_scripts_use_the_package(self):
        scripts = os.path.join(ARGS.source, "scripts")
        self.assertFalse(os.path.exists(os.path.join(scripts, "ddem_common.py")))
        for name in SCRIPTS:
            with open(os.path.join(scripts, name)) as f:
                text = f.read()
            for pattern in (r"^def (fail|note|say|fmt)\(", r"^class Failure", r"csv\.reader",
                            r"csv\.DictReader", r"h5py", r"\bglob\b", r"ddem_common"):
                self.assertIsNone(re.search(pattern, text, re.M), f"{name}: {pattern}")
            self.assertIn("main_guard(main)", text, name)
        p = subprocess.run(["/usr/bin/python3", os.path.join(scripts, "read_snapshot.py"),
                            self.a, "--csv", os.path.join(ARGS.work, "last.csv")],
                           capture_output=True, text=True)
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertIn(os.path.basename(self.run_a.snapshots[-1].file), p.stdout)


    def test_units_of_every_column(self):
        # Every column ddem writes has a unit, so no plot axis goes without one.
        for table in (self.run_a.series, self.run_a.macro):
            for name in table.names:
                self.assertIsNotNone(ddem.unit_of(name), name)
        self.assertEqual(ddem.axis_label("applied_load"), "applied_load [N]")
        self.assertEqual(ddem.axis_label("plate_fz"), "plate_fz [N]")
        self.assertEqual(ddem.axis_label("plate_travel"), "plate_travel [m]")
        self.assertEqual(ddem.axis_label("no_such_column"), "no_such_column")

    def test_reference_marks(self):
        self.assertEqual(ddem.reference_marks(self.run_a.scenario), {})  # it has none
        sc = {"reference": {"shortening": 1.9e-3, "probe_ux": 0.0, "time": 1.2e-3,
                            "source": "paper"}}
        marks = ddem.reference_marks(sc)
        self.assertEqual(marks["shortening"], ddem.Reference(1.9e-3, 1.2e-3, "paper"))
        self.assertEqual(marks["probe_ux"].value, 0.0)

    def test_compare_schemes_reports_the_compression(self):
        # --replot of two plate runs (here runs a and b stand for the lagged and the converged
        # one): the compression rows come from their macro.csv and broken_bonds.h5.
        cmp_dir = os.path.join(ARGS.work, "compare")
        shutil.rmtree(cmp_dir, ignore_errors=True)
        os.makedirs(cmp_dir)
        os.symlink(self.a, os.path.join(cmp_dir, "lagged"))
        os.symlink(self.b, os.path.join(cmp_dir, "converged"))
        p = subprocess.run(["/usr/bin/python3", os.path.join(ARGS.source, "scripts",
                                                             "compare_schemes.py"),
                            "--replot", cmp_dir, "--ddem", ARGS.ddem],
                           capture_output=True, text=True, env=cli_common.mpirun_env(),
                           timeout=300)
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
        with open(os.path.join(cmp_dir, "compare_summary.txt")) as f:
            cells = [re.split(r"\s{2,}", line.strip()) for line in f if line.startswith("  ")]
        rows = {c[0]: c[1:] for c in cells if len(c) >= 3}
        for label, run_dir in (("lagged", self.a), ("converged", self.b)):
            col = 0 if label == "lagged" else 1
            macro = ddem.read_macro(os.path.join(run_dir, "macro.csv"))
            self.assertEqual(float(rows["bonds broken at the end"][col]),
                             macro["bonds_broken"][-1], label)
            peak = max(macro["stress_plate"])
            self.assertAlmostEqual(float(rows["peak plate stress (Pa)"][col]) / peak, 1.0,
                                   places=5, msg=label)
            log = ddem.read_broken_bonds(os.path.join(run_dir, "broken_bonds.h5"))
            if len(log):
                tensile = sum(1 for m in log.mode if m == 1) / len(log)
                self.assertAlmostEqual(float(rows["tensile share of the failures"][col]),
                                       tensile, places=4, msg=label)

    def test_plot_series(self):
        sys.path.insert(0, os.path.join(ARGS.source, "scripts"))
        import plot_series
        rows = csv_lines(os.path.join(self.a, "series.csv"))
        zero = [name for k, name in enumerate(rows[0])
                if name != "time" and all(float(r[k]) == 0 for r in rows[1:])]
        self.assertIn("solver_residual", zero)  # a lagged run: the solver columns are zero
        plotted, skipped = plot_series.plan_columns(self.run_a.series)
        self.assertEqual(skipped, zero)
        self.assertEqual(plotted, [n for n in rows[0] if n != "time" and n not in zero])
        kept, _ = plot_series.plan_columns(self.run_a.series, keep={"probe_ux": None})
        self.assertIn("probe_ux", kept)
        self.assertEqual(plot_series.plan_columns(self.run_a.series, ["bonds_broken"]),
                         (["bonds_broken"], []))
        # The reference mark: a dashed line at the value, a point at its time when reached.
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots()
        ref = ddem.Reference(2.0e-6, 1.0e-6, "")
        plot_series.mark_reference(ax, ref, "shortening", 3.0e-6)
        ys = [list(line.get_ydata()) for line in ax.lines]
        self.assertIn([2.0e-6, 2.0e-6], ys)
        self.assertIn([2.0e-6], ys)
        self.assertEqual(ax.get_legend().get_texts()[0].get_text(),
                         "reference 2e-06 m at t = 1e-06 s")
        plt.close(fig)
        # End to end, with a reference in the run's scenario: PNGs and the note of what is out.
        out = os.path.join(ARGS.work, "plots")
        shutil.rmtree(out, ignore_errors=True)
        withref = os.path.join(ARGS.work, "run_with_reference")
        shutil.rmtree(withref, ignore_errors=True)
        os.makedirs(withref)
        shutil.copy(os.path.join(self.a, "series.csv"), withref)
        with open(os.path.join(self.a, "scenario.resolved.yaml")) as f:
            text = f.read()
        with open(os.path.join(withref, "scenario.resolved.yaml"), "w") as f:
            f.write(text.replace("\nprovenance:", "\nreference: {shortening: 1.0e-6, time: "
                                 "2.0e-6}\nprovenance:"))
        p = subprocess.run(["/usr/bin/python3", os.path.join(ARGS.source, "scripts",
                                                             "plot_series.py"), withref,
                            "--out", out], capture_output=True, text=True, timeout=120)
        self.assertEqual(p.returncode, 0, p.stderr)
        # shortening (zero: the test's scenario sets no monitor) stays for its reference.
        self.assertIn("shortening", zero)
        kept_out = [name for name in zero if name != "shortening"]
        self.assertIn("left out, zero in every row: " + ", ".join(kept_out) + "\n", p.stderr)
        for name in ("series.png", "load_shortening.png"):
            self.assertGreater(os.path.getsize(os.path.join(out, name)), 1000, name)

    def test_provenance(self):
        # The second run into run_a: its own command line, not the first run's.
        prov = self.run_a.provenance
        self.assertEqual(prov["ranks"], 2)
        self.assertEqual(prov["overrides"], [f"time.end={3.0e-6}", f"output.directory={self.a}"])
        self.assertEqual(prov, self.run_a.scenario["provenance"])
        self.assertEqual(ddem.Run(self.b).provenance["ranks"], 1)
        # summary.txt's block says the same.
        self.assertEqual(self.run_a.summary.provenance, prov)


if __name__ == "__main__":
    cli_common.main(sys.modules[__name__])
