#!/usr/bin/python3
"""scripts/bench_peers.py --quick: LAMMPS (examples/bench/lammps_sc_lattice.in) and ddem_bench
alternately on the same 12^3 simple-cubic lattice, 2 repeats. Checks that both codes built the
same number of particles, that peers.csv and runs.csv hold every measurement with consistent
minima, medians and ratios, that peers.md carries the date, machine and commit, that the ddem-only
cases (FCC, and a packing with --specimen) are collected per mode and rank count with their
per-phase figures, and exit status 2 for bad arguments and a missing LAMMPS; and ddem_bench
--specimen on a small bonded packing. The figures themselves are not judged (no timed
assertions).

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


def read_records(path):
    with open(path) as f:
        return [json.loads(line) for line in f if line.strip()]


def check_cases(test, out, case, particles, ranks):
    """cases.csv has one row per mode and rank count of `case`, whose min and median are those of
    the BENCH records in case_runs.jsonl, with every phase column and a positive contact phase."""
    rows = read_rows(os.path.join(out, "cases.csv"))
    records = read_records(os.path.join(out, "case_runs.jsonl"))
    test.assertEqual([(r["case"], r["mode"], int(r["ranks"])) for r in rows],
                     [(case, m, n) for n in ranks for m in ("rigid", "deformable")])
    for r in rows:
        mine = [x for x in records if (x["case"], x["mode"], x["ranks"]) ==
                (r["case"], r["mode"], int(r["ranks"]))]
        test.assertEqual(len(mine), 2, r)  # the quick repeats
        core = [x["step_us"] * x["ranks"] for x in mine]
        test.assertEqual(int(r["particles"]), particles, r)
        test.assertAlmostEqual(float(r["min_us"]), min(core), delta=1e-5 * min(core))
        test.assertAlmostEqual(float(r["median_us"]), statistics.median(core),
                               delta=1e-5 * max(core))
        test.assertGreater(float(r["contact_us"]), 0.0, r)
        if r["mode"] == "deformable":
            test.assertGreater(float(r["strain_us"]), 0.0, r)
        test.assertGreater(float(r["bytes_per_particle"]), 0.0, r)
    with open(os.path.join(out, "cases.md")) as f:
        text = f.read()
    test.assertIn("| case | mode | ranks |", text)
    test.assertEqual(len([l for l in text.splitlines() if l.startswith(f"| {case} |")]),
                     len(rows))


class Cases(unittest.TestCase):
    """The ddem-only cases of bench_peers.py --quick (FCC with 5 sites per edge, 1 and 2 ranks)."""

    def test_a_fcc_is_collected_per_mode_and_rank_count(self):
        out = os.path.join(ARGS.work, "peers")
        if not os.path.isfile(os.path.join(out, "cases.csv")):
            proc = peers("--quick", "--out", out)
            self.assertEqual(proc.returncode, 0, proc.stdout + proc.stderr)
        check_cases(self, out, "fcc", 5 ** 3 + 3 * 5 * 4 ** 2, [1, 2])  # n^3 + 3 n (n - 1)^2

    def test_b_bad_case_options_exit_2(self):
        work = os.path.join(ARGS.work, "peers_bad_cases")
        for extra, message in ((["--cases", "bcc"], "--cases: unknown case 'bcc'"),
                               (["--cases", "packing"], "--cases packing needs --specimen"),
                               (["--specimen", "/nonexistent.h5"], "--specimen: no such file"),
                               (["--case-ranks", "1,x"], "--case-ranks: expected")):
            p = peers("--quick", "--out", work, *extra)
            self.assertEqual(p.returncode, 2, p.stderr)
            self.assertIn(message, p.stderr)
            self.assertFalse(os.path.exists(work), "nothing is written before the input is valid")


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
        # bench_peers.py collects the same file as its packing case.
        out = os.path.join(work, "peers")
        peers_run = peers("--quick", "--cases", "packing", "--specimen", specimen,
                          "--case-ranks", "2", "--out", out)
        self.assertEqual(peers_run.returncode, 0, peers_run.stdout + peers_run.stderr)
        check_cases(self, out, "packing", 1500, [2])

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
