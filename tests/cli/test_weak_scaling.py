#!/usr/bin/python3
"""scripts/weak_scaling.py --quick: a bonded lattice of about 20,000 particles per rank on 1 and
2 ranks, 20 steps each. Checks weak_scaling.csv (one row per rank count, positive set-up
seconds, peak RSS per rank, step time; the P = 1 ratios are 1), the set-up and peak-RSS line of
every run's summary.txt and the new timings.csv columns, that a second call without --force
runs nothing and keeps the rows, that a size estimated not to fit in memory is refused (exit
status 2, no row, no run), and exit status 2 on bad arguments.

usage: test_weak_scaling.py --ddem PATH --mpiexec PATH --source DIR --work DIR
"""
import csv
import os
import re
import shutil
import subprocess
import sys
import unittest

import cli_common

ARGS = None
SUMMARY_LINE = re.compile(r"^  set-up (\S+) s; peak RSS per rank: min (\S+) MB, mean (\S+) MB, "
                          r"max (\S+) MB$", re.M)


def weak(*extra):
    script = os.path.join(ARGS.source, "scripts", "weak_scaling.py")
    cmd = ["/usr/bin/python3", script, "--ddem", ARGS.ddem, "--mpirun", ARGS.mpiexec,
           "--out", Weak.out, *extra]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600,
                          env=cli_common.mpirun_env())


def read_rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


class Weak(unittest.TestCase):
    out = None

    @classmethod
    def setUpClass(cls):
        cls.out = os.path.join(ARGS.work, "weak")
        shutil.rmtree(cls.out, ignore_errors=True)
        cls.first = weak("--quick")
        cls.csv = os.path.join(cls.out, "weak_scaling.csv")
        cls.rows = read_rows(cls.csv) if os.path.exists(cls.csv) else []

    def test_a_one_row_per_rank_count(self):
        self.assertEqual(self.first.returncode, 0, self.first.stdout + self.first.stderr)
        self.assertEqual([int(r["ranks"]) for r in self.rows], [1, 2])
        for r in self.rows:
            p = int(r["ranks"])
            n = int(r["lattice_n"])
            self.assertEqual(int(r["particles"]), n ** 3, r)
            self.assertLess(abs(n ** 3 / (20000 * p) - 1), 0.15, r)
            self.assertEqual(int(r["steps"]), 20, r)
            for c in ("setup_seconds", "peak_rss_mb_min", "peak_rss_mb_max", "loop_seconds",
                      "step_seconds", "core_us_per_particle_step", "rss_max_ratio",
                      "efficiency"):
                self.assertGreater(float(r[c]), 0, f"P = {p}: {c}")
            self.assertLessEqual(float(r["peak_rss_mb_min"]), float(r["peak_rss_mb_max"]))
        self.assertEqual(float(self.rows[0]["rss_max_ratio"]), 1.0)
        self.assertEqual(float(self.rows[0]["efficiency"]), 1.0)
        self.assertRegex(self.first.stdout, r"weak scaling: 20000 particles per rank, 20 steps")

    def test_b_run_reports(self):
        for p in (1, 2):
            run_dir = os.path.join(self.out, f"np{p}_r1")
            with open(os.path.join(run_dir, "summary.txt")) as f:
                m = SUMMARY_LINE.search(f.read())
            self.assertIsNotNone(m, f"np{p}: no set-up / peak RSS line in summary.txt")
            setup, lo, mean, hi = (float(g) for g in m.groups())
            self.assertGreater(setup, 0)
            self.assertGreater(lo, 0)
            self.assertLessEqual(lo, mean)
            self.assertLessEqual(mean, hi)
            timings = read_rows(os.path.join(run_dir, "timings.csv"))
            self.assertEqual(len(timings), 1)
            t = timings[0]
            self.assertEqual(int(t["ranks"]), p)
            for c in ("ranks", "particles", "steps", "loop_seconds", "output"):
                self.assertIn(c, t)  # the columns before the new ones stay
            row = self.rows[p - 1]
            self.assertAlmostEqual(float(t["peak_rss_mb_max"]), float(row["peak_rss_mb_max"]),
                                   delta=0.01 * float(row["peak_rss_mb_max"]))
            self.assertAlmostEqual(float(t["setup_seconds"]), float(row["setup_seconds"]),
                                   delta=1e-3 + 1e-3 * float(row["setup_seconds"]))

    def test_c_resume_refusal_and_bad_arguments(self):
        with open(self.csv) as f:
            before = f.read()
        again = weak("--quick")
        self.assertEqual(again.returncode, 0, again.stdout + again.stderr)
        self.assertEqual(again.stdout.count("(skipped: result row exists"), 2, again.stdout)
        with open(self.csv) as f:
            self.assertEqual(f.read(), before)
        # P = 4 is estimated from the measured rows; 50 MiB cannot hold four ranks.
        refused = weak("--quick", "--ranks", "1,2,4", "--max-memory-mb", "50")
        self.assertEqual(refused.returncode, 2, refused.stdout + refused.stderr)
        self.assertIn("P = 4", refused.stderr)
        self.assertIn("not started", refused.stderr)
        self.assertNotIn("Traceback", refused.stderr)
        self.assertFalse(os.path.exists(os.path.join(self.out, "np4_r1")))
        self.assertEqual(len(read_rows(self.csv)), 2)
        for bad, option in ((["--ranks", "a,b"], "--ranks"), (["--per-rank", "0"], "--per-rank"),
                            (["--steps", "x"], "--steps"),
                            (["--set", "time.end=1"], "time.end")):
            r = weak(*bad)
            self.assertEqual(r.returncode, 2, f"{bad}: {r.stderr}")
            self.assertIn(option, r.stderr)
            self.assertNotIn("Traceback", r.stderr)


if __name__ == "__main__":
    cli_common.main(sys.modules[__name__])
