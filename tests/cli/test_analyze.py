#!/usr/bin/python3
"""`ddem analyze` and the `macro` scenario section through the program: a short rigid
compression of a small random packing on 2 ranks, then the analysis (E, nu, Voigt, peak), the
validation of the `macro` keys, and exit code 2 for directories that are not runs or have no
macro data, and that `ddem analyze --json` writes the printed values.

usage: test_analyze.py --ddem PATH --mpiexec PATH --work DIR
"""
import argparse
import csv
import json
import math
import os
import re
import shutil
import subprocess
import sys
import unittest

ARGS = None

SCENARIO = """\
title: analyze test
specimen:
  packing:
    cylinder: {diameter: 0.012, height: 0.012}
    radius: {distribution: normal, mean: 1.0e-3, std: 0.15e-3, min: 0.7e-3, max: 1.3e-3}
    porosity: 0.36
    seed: 3
material: {density: 2780, kn: 3.136e7, kt_over_kn: 0.2, friction: 0.5, xi_n: 0.3, xi_t: 0.3,
           bond: {gap_tolerance: 0.05}}
damping: {alpha_t: 0.2, alpha_r: 0.2}
walls:
  - {name: base, point: [0, 0, 0], normal: [0, 0, 1], kn: 3.0e8}
  - {name: top_plate, point: [0, 0, 0.012], normal: [0, 0, -1], velocity: [0, 0, -0.05],
     kn: 3.0e8}
MACRO
time: {end: 8.0e-5}
output: {directory: OUTDIR, snapshot_every: 100000000, progress: false}
"""
MACRO = "macro: {plate: top_plate, base: base, axis: z, cylinder: auto, every: 200}"


def run(*args, ranks=None):
    cmd = [ARGS.ddem, *args]
    if ranks:
        cmd = [ARGS.mpiexec, "-n", str(ranks), "--oversubscribe", *cmd]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300)


def write(name, text):
    path = os.path.join(ARGS.work, name)
    with open(path, "w") as f:
        f.write(text)
    return path


class Analyze(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.out = os.path.join(ARGS.work, "run")
        shutil.rmtree(cls.out, ignore_errors=True)
        path = write("run.yaml", SCENARIO.replace("MACRO", MACRO).replace("OUTDIR", cls.out))
        cls.result = run("run", path, "--quiet", ranks=2)

    def test_run_writes_macro_data(self):
        self.assertEqual(self.result.returncode, 0, self.result.stderr)
        with open(os.path.join(self.out, "macro.csv")) as f:
            rows = list(csv.DictReader(f))
        self.assertGreater(len(rows), 10)
        last = rows[-1]
        self.assertGreater(float(last["stress_plate"]), 0)
        self.assertGreater(float(last["strain_axial"]), 0)
        self.assertLess(float(last["strain_radial"]), 0)
        self.assertAlmostEqual(float(last["strain_plate"]), 0.05 * 8e-5 / 0.012, delta=1e-7)
        with open(os.path.join(self.out, "specimen_stats.csv")) as f:
            stats = next(csv.DictReader(f))
        self.assertGreater(int(stats["contacts"]), int(stats["particles"]))
        with open(os.path.join(self.out, "summary.txt")) as f:
            self.assertIn("peak axial stress", f.read())
        with open(os.path.join(self.out, "scenario.resolved.yaml")) as f:
            self.assertIn("cylinder: auto", f.read())

    def test_force_displacement_plot(self):
        self.assertEqual(self.result.returncode, 0, self.result.stderr)
        plots = os.path.join(ARGS.work, "plots")
        shutil.rmtree(plots, ignore_errors=True)
        script = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scripts",
                              "plot_series.py")
        p = subprocess.run(["/usr/bin/python3", script, os.path.join(self.out, "macro.csv"),
                            "--out", plots],
                           capture_output=True, text=True)
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertIn("force_displacement.png", p.stdout)
        self.assertGreater(os.path.getsize(os.path.join(plots, "force_displacement.png")), 1000)

    def test_analyze_prints_fit_voigt_and_peak(self):
        r = run("analyze", self.out)
        self.assertEqual(r.returncode, 0, r.stderr)
        m = re.search(r"^  E = (\S+) Pa \(bagi strain\), correlation (\S+)", r.stdout, re.M)
        self.assertIsNotNone(m, r.stdout)
        E, corr = float(m.group(1)), float(m.group(2))
        v = re.search(r"Voigt E = (\S+) Pa", r.stdout)
        self.assertGreater(E, 0)
        self.assertGreater(corr, 0.99)
        # Voigt's E is Eq. 44 with the run's N_c, V0 and <rho^2> (measured: the rigid E from
        # Bagi's strain exceeds it, 1.41e10 against 1.31e10 Pa, on this 12 mm specimen).
        with open(os.path.join(self.out, "specimen_stats.csv")) as f:
            st = next(csv.DictReader(f))
        ratio = 0.2
        ev = (4 * float(st["contacts"]) * float(st["mean_square_radius"]) * 3.136e7
              / (3 * float(st["volume"])) * (2 + 3 * ratio) / (4 + ratio))
        self.assertAlmostEqual(float(v.group(1)) / ev, 1.0, delta=1e-5)
        self.assertRegex(r.stdout, r"Voigt nu 0\.190476 \(Eq\. 45\)")  # (1 - 0.2) / 4.2
        self.assertIn("peak stress", r.stdout)
        r2 = run("analyze", self.out, "--range", "1e-4", "3e-4", "--strain", "plate")
        self.assertEqual(r2.returncode, 0, r2.stderr)
        self.assertIn("plate strain in [0.0001, 0.0003]", r2.stdout)

    def test_analyze_json_matches_printed_values(self):
        path = os.path.join(ARGS.work, "analyze.json")
        if os.path.exists(path):
            os.remove(path)
        r = run("analyze", self.out, "--json", path)
        self.assertEqual(r.returncode, 0, r.stderr)
        plain = run("analyze", self.out)
        self.assertEqual(r.stdout, plain.stdout)  # the text output does not change
        with open(path) as f:
            j = json.load(f)
        num = r"([-+0-9.eE]+)"
        printed = {  # regex on the text output -> JSON key (group order)
            r"N_p " + num + r", N_c " + num + r", n_c " + num + r" \(Eq\. 46\), porosity e "
            + num: ["particles", "contacts", "coordination", "porosity"],
            r"mean radius " + num + r" m, mean square radius " + num:
                ["mean_radius", "mean_square_radius"],
            r"k_n " + num + r" N/m, r = k_t/k_n " + num: ["kn", "kt_over_kn"],
            r"\[10%, 50%\] of the peak, (\d+) samples": ["range_samples"],
            r"  E = " + num + r" Pa \(bagi strain\), correlation " + num:
                ["E", "E_correlation"],
            r"E_plate = " + num + r" Pa \(plate strain, Eq\. 57\), correlation " + num:
                ["E_plate", "E_plate_correlation"],
            r"  nu = " + num + r" \(Bagi.*correlation " + num: ["nu", "nu_correlation"],
            r"= " + num + r" \(Eq\. 51/53\);  Voigt " + num + r" \(Eq\. 44 \+ 59\), " + num:
                ["E_hat", "voigt_E_hat", "voigt_phi_E"],
            r"Voigt E = " + num + r" Pa \(Eq\. 44 with Eq\. 59\), " + num:
                ["voigt_E", "voigt_E_eq48"],
            r"Voigt nu " + num: ["voigt_nu"],
            r"E / E_Voigt = " + num + r", nu - nu_Voigt = " + num:
                ["E_over_voigt_E", "nu_minus_voigt_nu"],
            r"peak stress = " + num + r" Pa \(plate, Eq\. 55\) at plate strain " + num
            + r", Bagi strain " + num + r"; averaged " + num:
                ["peak_stress", "peak_strain_plate", "peak_strain_bagi", "peak_stress_avg"],
            r"\((\d+) rows of macro\.csv\)": ["macro_rows"],
        }
        checked = set()
        for pattern, keys in printed.items():
            m = re.search(pattern, r.stdout)
            self.assertIsNotNone(m, pattern + "\n" + r.stdout)
            for k, text in zip(keys, m.groups()):
                v = float(text)
                # The text has 4-7 significant digits: agree to the last printed one.
                digits = len(text.lower().split("e")[0].replace("-", "").replace("+", "")
                             .replace(".", "").lstrip("0")) or 1
                tol = 0.51 * 10.0 ** (math.floor(math.log10(abs(v))) - digits + 1) if v else 1e-6
                if "." in text and "e" not in text.lower():
                    tol = 0.51 * 10.0 ** -len(text.split(".")[1])
                self.assertAlmostEqual(j[k], v, delta=tol, msg=f"{k}: json {j[k]} text {text}")
                checked.add(k)
        self.assertEqual(j["deformable"], False)
        self.assertIsNone(j["E_p"])  # rigid: no particle modulus
        self.assertIsNone(j["kn_over_Ep_rho"])
        self.assertEqual(j["strain"], "bagi")
        self.assertEqual(j["range_kind"], "stress_fraction")
        self.assertEqual((j["range_lo"], j["range_hi"]), (0.1, 0.5))
        self.assertEqual(j["run_dir"], self.out)
        self.assertGreaterEqual(len(checked), 28)
        # --range is reported as given; a missing file name is an error.
        r2 = run("analyze", self.out, "--range", "1e-4", "3e-4", "--strain", "plate", "--json",
                 path)
        self.assertEqual(r2.returncode, 0, r2.stderr)
        with open(path) as f:
            j2 = json.load(f)
        self.assertEqual((j2["range_kind"], j2["strain"]), ("strain", "plate"))
        self.assertEqual((j2["range_lo"], j2["range_hi"]), (1e-4, 3e-4))
        r3 = run("analyze", self.out, "--json")
        self.assertEqual(r3.returncode, 2)
        self.assertIn("--json needs a file name", r3.stderr)

    def test_analyze_errors(self):
        r = run("analyze", os.path.join(ARGS.work, "does-not-exist"))
        self.assertEqual(r.returncode, 2)
        self.assertIn("is not a run directory", r.stderr)
        plain = os.path.join(ARGS.work, "plain")
        os.makedirs(plain, exist_ok=True)
        with open(os.path.join(plain, "scenario.resolved.yaml"), "w") as f:
            f.write("title: x\n")
        r = run("analyze", plain)
        self.assertEqual(r.returncode, 2)
        self.assertIn("has no macro data", r.stderr)
        # A FIFO in place of macro.csv is refused at once instead of blocking the reader.
        fifo_dir = os.path.join(ARGS.work, "fifo")
        shutil.rmtree(fifo_dir, ignore_errors=True)
        shutil.copytree(self.out, fifo_dir)
        os.remove(os.path.join(fifo_dir, "macro.csv"))
        os.mkfifo(os.path.join(fifo_dir, "macro.csv"))
        r = run("analyze", fifo_dir)
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("expected a regular file", r.stderr)
        r = run("analyze", self.out, "--range", "1e-4")
        self.assertEqual(r.returncode, 2)
        r = run("analyze", self.out, "--range", "0.5", "0.6")
        self.assertEqual(r.returncode, 2)
        self.assertIn("samples in the linear range", r.stderr)

    def test_macro_keys_are_validated(self):
        bad = {
            "macro: {plate: nowhere, base: base}": "the name of a wall among [base, top_plate]",
            "macro: {plate: base, base: base}": "a wall other than the plate",
            "macro: {plate: top_plate, base: base, cylinder: {diameter: 0.01}}": "height",
            "macro: {plate: top_plate, base: base, cylinder: big}": "auto or a map",
            "macro: {plate: top_plate, base: base, every: -1}": "an integer >= 0",
            "macro: {plate: top_plate, base: base, axis: w}": "one of x | y | z",
            "macro: {plate: top_plate, base: base, colour: red}": "unknown key 'colour'",
        }
        for text, message in bad.items():
            path = write("bad.yaml", SCENARIO.replace("MACRO", text).replace("OUTDIR", "x"))
            r = run("run", path, "--quiet")
            self.assertEqual(r.returncode, 2, text)
            self.assertIn(message, r.stderr, text)


if __name__ == "__main__":
    p = argparse.ArgumentParser()
    p.add_argument("--ddem", required=True)
    p.add_argument("--mpiexec", required=True)
    p.add_argument("--work", required=True)
    ARGS, rest = p.parse_known_args()
    os.makedirs(ARGS.work, exist_ok=True)
    unittest.main(argv=[sys.argv[0], *rest])
