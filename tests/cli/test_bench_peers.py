#!/usr/bin/python3
"""scripts/bench_peers.py --quick: LAMMPS (examples/bench/lammps_sc_lattice.in) and ddem_bench
alternately on the same 12^3 simple-cubic lattice, 2 repeats. Checks that both codes built the
same number of particles, that peers.csv and runs.csv hold every measurement with consistent
minima, medians and ratios, that peers.md carries the date, machine and commit, and exit status 2
for bad arguments and a missing LAMMPS; and ddem_bench --specimen on a small bonded packing. The
figures themselves are not judged (no timed assertions).

usage: test_bench_peers.py --ddem PATH --mpiexec PATH --source DIR --work DIR
"""
import csv
import datetime
import json
import os
import shutil
import statistics
import subprocess
import sys
import unittest

import cli_common

ARGS = None


def peers(*extra):
    script = os.path.join(ARGS.source, "scripts", "bench_peers.py")
    bench = os.path.join(os.path.dirname(ARGS.ddem), "ddem_bench")
    cmd = ["/usr/bin/python3", script, "--ddem-bench", bench, "--mpirun", ARGS.mpiexec, *extra]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600,
                          env=cli_common.mpirun_env())


def read_rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


class Peers(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.out = os.path.join(ARGS.work, "peers")
        shutil.rmtree(cls.out, ignore_errors=True)
        cls.proc = peers("--quick", "--out", cls.out)

    def test_a_same_lattice_for_both_codes(self):
        self.assertEqual(self.proc.returncode, 0, self.proc.stdout + self.proc.stderr)
        rows = read_rows(os.path.join(self.out, "peers.csv"))
        self.assertEqual([(r["code"], r["mode"]) for r in rows],
                         [("LAMMPS", "rigid"), ("ddem", "rigid"), ("ddem", "deformable")])
        for r in rows:
            self.assertEqual(int(r["particles"]), 12 ** 3, r)

    def test_b_minima_medians_and_ratios_agree_with_the_runs(self):
        runs = read_rows(os.path.join(self.out, "runs.csv"))
        self.assertEqual(len(runs), 6)  # 2 repeats x (LAMMPS, ddem rigid, ddem deformable)
        rows = {(r["code"], r["mode"]): r for r in read_rows(os.path.join(self.out, "peers.csv"))}
        lmp_min = float(rows[("LAMMPS", "rigid")]["min_us"])
        for key, r in rows.items():
            values = [float(x["us_per_particle_step"]) for x in runs
                      if (x["code"], x["mode"]) == key]
            self.assertEqual(len(values), 2, key)
            self.assertTrue(all(v > 0 for v in values), values)
            self.assertAlmostEqual(float(r["min_us"]), min(values), delta=1e-5 * min(values))
            self.assertAlmostEqual(float(r["median_us"]), statistics.median(values),
                                   delta=1e-5 * max(values))
            self.assertAlmostEqual(float(r["lammps_over_ddem_min"]), lmp_min / min(values),
                                   delta=1e-3 * lmp_min / min(values))

    def test_c_report_is_dated_with_machine_and_commit(self):
        with open(os.path.join(self.out, "peers.md")) as f:
            text = f.read()
        self.assertIn(datetime.date.today().isoformat(), text)
        self.assertIn("CPUs", text)
        self.assertIn("ddem ", text)
        self.assertIn("| ddem deformable | 1728 |", text)
        self.assertIn(text.strip().splitlines()[-1], self.proc.stdout)

    def test_d_bad_arguments_and_missing_lammps_exit_2(self):
        bad = peers("--n", "1", "--out", os.path.join(ARGS.work, "peers_bad"))
        self.assertEqual(bad.returncode, 2, bad.stderr)
        self.assertIn("--n must be >= 2", bad.stderr)
        missing = peers("--quick", "--lmp", "/nonexistent/lmp", "--out",
                        os.path.join(ARGS.work, "peers_missing"))
        self.assertEqual(missing.returncode, 2, missing.stderr)
        self.assertIn("LAMMPS '/nonexistent/lmp' does not exist", missing.stderr)
        self.assertEqual(len(missing.stderr.strip().splitlines()), 1, missing.stderr)


class BenchSpecimen(unittest.TestCase):
    """ddem_bench --specimen: a bonded particle file (a small packing from ddem generate) is
    measured like a lattice, rigid then deformable, on 2 ranks; a missing file is exit 2 with
    one message. The figures are not judged."""

    def bench(self, *extra):
        exe = os.path.join(os.path.dirname(ARGS.ddem), "ddem_bench")
        cmd = [ARGS.mpiexec, "-n", "2", "--oversubscribe", exe, *extra]
        return subprocess.run(cmd, capture_output=True, text=True, timeout=300,
                              env=cli_common.mpirun_env())

    def test_a_packing_is_measured_rigid_and_deformable(self):
        work = os.path.join(ARGS.work, "bench_specimen")
        shutil.rmtree(work, ignore_errors=True)
        os.makedirs(work)
        specimen = os.path.join(work, "packing.h5")
        gen = subprocess.run(
            [ARGS.mpiexec, "-n", "2", "--oversubscribe", ARGS.ddem, "generate",
             os.path.join(ARGS.source, "examples", "bench", "packing_box.yaml"), "--out",
             specimen, "--quiet", "--set", "specimen.packing.count=1500",
             "--set", "specimen.packing.box.max=[0.0222,0.0222,0.0222]"],
            capture_output=True, text=True, timeout=300, env=cli_common.mpirun_env())
        self.assertEqual(gen.returncode, 0, gen.stdout + gen.stderr)
        p = self.bench("--specimen", specimen, "--steps", "5", "--warmup", "5")
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
        lines = [json.loads(l[len("BENCH "):]) for l in p.stdout.splitlines()
                 if l.startswith("BENCH ")]
        self.assertEqual([l["mode"] for l in lines], ["rigid", "deformable"])
        for l in lines:
            self.assertEqual((l["lattice"], l["ranks"], l["particles"]), ("packing", 2, 1500))
            self.assertGreater(l["contacts_per_particle"], 1.0, l)  # bonded: a dense packing
            self.assertGreater(l["step_us"], 0, l)
        self.assertIn("DDEM overhead", p.stdout)

    def test_b_missing_file_is_exit_2(self):
        p = self.bench("--specimen", "/nonexistent/packing.h5", "--steps", "5")
        self.assertEqual(p.returncode, 2, p.stderr)
        errors = [l for l in p.stderr.splitlines() if l.startswith("ddem_bench: error:")]
        self.assertEqual(len(errors), 1, p.stderr)
        self.assertIn("/nonexistent/packing.h5", errors[0])
        # The message names the option that gave the file.
        self.assertTrue(errors[0].startswith("ddem_bench: error: --specimen: "), errors[0])


if __name__ == "__main__":
    cli_common.main(sys.modules[__name__])
