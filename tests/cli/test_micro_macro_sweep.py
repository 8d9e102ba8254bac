#!/usr/bin/python3
"""scripts/micro_macro_sweep.py on its two built-in demonstration packings (about 250 particles
each, D = H = 10 mm, COV 0.215 and 0.174) over a minimal grid: k_t/k_n {0, 0.5}, rigid and
nu_p {0.05, 0.45} at k_n/(E_p rho) = 0.448, the family point k_n/(E_p rho) = 1 at nu_p 0.45,
and the similarity scales 1, 0.1, 0.01. Checks the paper's trends on results.csv (deformable E
below rigid E; nu(0.45) > nu(rigid) > nu(0.05); E lower at k_n/(E_p rho) = 1), the similarity
within 1%, that every run is in results.csv with status ok and no broken bond, the figures,
that a second call runs nothing (resumable), and that a tolerance below the measured similarity
difference gives exit status 1.

usage: test_micro_macro_sweep.py --ddem PATH --mpiexec PATH --source DIR --work DIR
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
GRID = ["--kt", "0,0.5", "--nu", "0.05,0.45", "--family-x", "1.0", "--family-nu", "0.45",
        "--scales", "1,0.1,0.01"]


def sweep(*extra):
    script = os.path.join(ARGS.source, "scripts", "micro_macro_sweep.py")
    cmd = [sys.executable, script, "--ddem", ARGS.ddem, "--out", Sweep.out, "--jobs", "2",
           *GRID, *extra]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600,
                          env=cli_common.mpirun_env())


class Sweep(unittest.TestCase):
    out = None

    @classmethod
    def setUpClass(cls):
        cls.out = os.path.join(ARGS.work, "sweep")
        shutil.rmtree(cls.out, ignore_errors=True)
        cls.first = sweep()
        with open(os.path.join(cls.out, "results.csv")) as f:
            cls.rows = list(csv.DictReader(f))

    def row(self, spec, name):
        hits = [r for r in self.rows if r["specimen"] == spec and r["name"] == name]
        self.assertEqual(len(hits), 1, f"{spec}/{name}")
        return hits[0]

    def test_a_exit_status_and_every_run(self):
        self.assertEqual(self.first.returncode, 0, self.first.stdout + self.first.stderr)
        # Per specimen: 2 k_t/k_n x (rigid + 2 nu_p + the family point) = 8; the similarity
        # runs at 0.1 add 3 on the first specimen (k_t/k_n = 0.1 is not in the grid).
        self.assertEqual(len(self.rows), 8 + 8 + 3)
        for r in self.rows:
            self.assertEqual(r["status"], "ok", r)
            self.assertEqual(r["bonds_broken"], "0", r)
            self.assertGreater(float(r["E_correlation"]), 0.99, r)
            self.assertTrue(os.path.exists(os.path.join(self.out, r["run_dir"],
                                                        "analysis.json")))
        self.assertEqual({r["specimen"] for r in self.rows}, {"cov0.215", "cov0.174"})

    def test_b_trends(self):
        for spec in ("cov0.215", "cov0.174"):
            for kt in ("0", "0.5"):
                rigid = self.row(spec, f"kt{kt}_rigid")
                lo = self.row(spec, f"kt{kt}_nu0.05_x0.448")
                hi = self.row(spec, f"kt{kt}_nu0.45_x0.448")
                soft = self.row(spec, f"kt{kt}_nu0.45_x1")
                where = f"{spec} k_t/k_n {kt}"
                for d in (lo, hi, soft):
                    self.assertLess(float(d["E"]), float(rigid["E"]), where)
                self.assertGreater(float(hi["nu"]), float(rigid["nu"]), where)
                self.assertGreater(float(rigid["nu"]), float(lo["nu"]), where)
                self.assertLess(float(soft["E"]), float(hi["E"]), where)
                self.assertAlmostEqual(float(hi["kn_over_Ep_rho"]), 0.448, delta=1e-9)
        self.assertRegex(self.first.stdout, r"HOLDS +deformable E below rigid E")
        self.assertNotIn("DOES NOT HOLD", self.first.stdout)

    def test_c_similarity_and_figures(self):
        m = re.search(r"largest relative difference of sigma_zz rho/k_n (\S+) \(tolerance 0.01\)"
                      r": WITHIN", self.first.stdout)
        self.assertIsNotNone(m, self.first.stdout)
        self.assertLess(float(m.group(1)), 0.01)
        sim = sorted((r for r in self.rows if "similar" in r["groups"]),
                     key=lambda r: float(r["scale"]))
        self.assertEqual([float(r["scale"]) for r in sim], [0.01, 0.1, 1.0])
        for r in sim:
            self.assertAlmostEqual(float(r["E_hat"]) / float(sim[-1]["E_hat"]), 1.0, delta=0.01)
            self.assertAlmostEqual(float(r["kn"]), 3.5e7 * float(r["scale"]), delta=1.0)
        for n in (21, 22, 23, 24, 25, 26):
            path = os.path.join(self.out, f"fig{n}.png")
            self.assertTrue(os.path.getsize(path) > 10000, path)
        self.assertTrue(os.path.exists(os.path.join(self.out, "summary.txt")))

    def test_d_resume_and_tolerance(self):
        # Nothing is run again; a tolerance below the measured difference fails the check.
        r = sweep("--similarity-tolerance", "1e-14")
        self.assertEqual(r.returncode, 1, r.stdout + r.stderr)
        self.assertEqual(r.stdout.count("(skipped: analysis exists)"), len(self.rows))
        self.assertRegex(r.stdout, r"ABOVE tolerance")
        bad = sweep("--kt", "a,b")
        self.assertEqual(bad.returncode, 2)
        self.assertIn("--kt", bad.stderr)


if __name__ == "__main__":
    cli_common.main(sys.modules[__name__])
