#!/usr/bin/python3
"""scripts/bench_packing.py --quick: one 5,000-particle packing generated on 1 and 2 ranks.
Checks that both files hold the same positions and radii bit for bit (the script's own check,
repeated here independently with h5py), that packing.csv and packing.md agree with the times
the script printed, and exit status 2 for bad arguments and a missing ddem. The figures
themselves are not judged (no timed assertions).

usage: test_bench_packing.py --ddem PATH --mpiexec PATH --source DIR --work DIR
"""
import csv
import datetime
import os
import re
import shutil
import subprocess
import sys
import unittest

import cli_common

ARGS = None


def bench(*extra):
    script = os.path.join(ARGS.source, "scripts", "bench_packing.py")
    cmd = ["/usr/bin/python3", script, "--ddem", ARGS.ddem, "--mpirun", ARGS.mpiexec, *extra]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600,
                          env=cli_common.mpirun_env())


class BenchPacking(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.out = os.path.join(ARGS.work, "packing")
        shutil.rmtree(cls.out, ignore_errors=True)
        cls.proc = bench("--quick", "--out", cls.out)

    def test_a_the_same_packing_on_1_and_2_ranks(self):
        self.assertEqual(self.proc.returncode, 0, self.proc.stdout + self.proc.stderr)
        import h5py
        import numpy as np
        files = [os.path.join(self.out, f"np{p}_r0.h5") for p in (1, 2)]
        with h5py.File(files[0], "r") as a, h5py.File(files[1], "r") as b:
            self.assertEqual(a["radius"].shape, (5000,))
            for name in ("position", "radius"):
                self.assertTrue(np.array_equal(a[name][()], b[name][()]), name)

    def test_b_table_agrees_with_the_runs(self):
        printed = {int(p): float(t) for p, t in
                   re.findall(r"^  (\d+) rank\(s\), repeat 1: ([0-9.]+) s$", self.proc.stdout,
                              re.M)}
        self.assertEqual(sorted(printed), [1, 2], self.proc.stdout)
        with open(os.path.join(self.out, "packing.csv"), newline="") as f:
            rows = {int(r["ranks"]): r for r in csv.DictReader(f)}
        self.assertEqual(sorted(rows), [1, 2])
        for p, r in rows.items():
            self.assertAlmostEqual(float(r["min_s"]), printed[p], delta=0.051)
            self.assertEqual(r["same_bits"], "1")
        self.assertAlmostEqual(float(rows[2]["speedup"]),
                               float(rows[1]["min_s"]) / float(rows[2]["min_s"]), delta=1e-3)
        with open(os.path.join(self.out, "packing.md")) as f:
            text = f.read()
        self.assertIn(datetime.date.today().isoformat(), text)
        self.assertIn("5,000 particles", text)

    def test_c_bad_arguments_and_missing_ddem_exit_2(self):
        for args, message in ((["--count", "10"], "--count"),
                              (["--ranks", "1,x"], "--ranks"),
                              (["--porosity", "0.1"], "--porosity")):
            bad = bench(*args, "--out", os.path.join(ARGS.work, "packing_bad"))
            self.assertEqual(bad.returncode, 2, bad.stderr)
            self.assertIn(message, bad.stderr)
        script = os.path.join(ARGS.source, "scripts", "bench_packing.py")
        missing = subprocess.run(["/usr/bin/python3", script, "--quick", "--ddem",
                                  "/nonexistent/ddem", "--out",
                                  os.path.join(ARGS.work, "packing_missing")],
                                 capture_output=True, text=True, timeout=60)
        self.assertEqual(missing.returncode, 2, missing.stderr)
        self.assertIn("/nonexistent/ddem", missing.stderr)


if __name__ == "__main__":
    cli_common.main(sys.modules[__name__])
