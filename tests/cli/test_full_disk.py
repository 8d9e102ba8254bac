#!/usr/bin/python3
"""A full disk (issue 16, defect class 12): a write that fails with ENOSPC or EFBIG, in any
output, ends the run with exit status 1 and one `ddem: error:` line naming the file and the
system's reason; no `.tmp` file and no lock is left behind, and what was written before stays
whole (the last checkpoint restarts and finishes the run as if nothing had happened).

ENOSPC comes from full_disk_shim.so (LD_PRELOAD, built beside this test): the opens of one file
for writing get /dev/full in its place, after the first `skip` of them. EFBIG comes from a file
size limit (RLIMIT_FSIZE, `ulimit -f`) with SIGXFSZ ignored, so that write() fails instead of
killing the process; the shim sets it in the ranks at their first output (a limit from the
start breaks the shared-memory files of mpirun and MPI). No mount, no root needed. Every run is
on 2 MPI ranks, a few seconds each.

usage: test_full_disk.py --ddem PATH --mpiexec PATH --source DIR --work DIR --shim PATH
"""
import argparse
import csv
import os
import shutil
import subprocess
import sys
import unittest
import xml.etree.ElementTree as ET

import h5py

import cli_common

ARGS = None
SHIM = None
RANKS = 2

SCENARIO = """specimen:
  lattice: {counts: [2, 2, 2], radius: 1.0e-3}
material: {density: 7800, kn: 1.0e8, xi_n: 0.5, deformable: true, E_p: 2.0e11, nu_p: 0.3}
sets:
  top: {layer: {axis: z, side: max}}
  bottom: {layer: {axis: z, side: min}}
constraints:
  - {set: bottom, fix: [x, y, z]}
loads:
  - {set: top, curve: [[0, 0], [1.0e-5, 10.0]]}
time: {end: 1.0e-5}
output: {directory: out, snapshot_every: 10, series_every: 5, progress: false}
checkpoint: {every: 20}
"""

NO_SPACE = "No space left on device"

# (name, file whose opens fail, opens let through first, fragment of the message)
ENOSPC_CASES = [
    ("series", "out/series.csv", 0, "cannot write 'out/series.csv'"),
    ("snapshot", "out/snapshots/snap_000000010.h5.tmp", 0,
     "HDF5 snapshot 'out/snapshots/snap_000000010.h5' (its temporary copy removed): failed "
     "to write"),
    ("xdmf", "out/particles.xdmf.tmp", 1, "cannot write XDMF index 'out/particles.xdmf'"),
    ("broken_bonds", "out/broken_bonds.h5.tmp", 1,
     "broken-bond file 'out/broken_bonds.h5' (its temporary copy removed): failed to write"),
    ("checkpoint", "out/checkpoint.h5.tmp", 1,
     "checkpoint 'out/checkpoint.h5' (its temporary copy removed): failed to write"),
    ("summary", "out/summary.txt.tmp", 0, "cannot write summary 'out/summary.txt'"),
    ("resolved_scenario", "out/scenario.resolved.yaml.tmp", 0,
     "cannot write resolved scenario 'out/scenario.resolved.yaml'"),
]


def run_ddem(argv, cwd, env_extra=None):
    env = cli_common.mpirun_env()
    env.update(env_extra or {})
    cmd = [ARGS.mpiexec, "-n", str(RANKS), "--oversubscribe"]
    for name in (env_extra or {}):
        cmd += ["-x", name]
    cmd += [ARGS.ddem] + argv
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=cwd, timeout=120)
    return p.returncode, p.stderr


def fresh(name):
    work = os.path.join(ARGS.work, name)
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    with open(os.path.join(work, "scenario.yaml"), "w", encoding="utf-8") as f:
        f.write(SCENARIO)
    return work


def shim_env(match, skip=0, size_limit=None):
    env = {"LD_PRELOAD": SHIM, "DDEM_FULL_DISK_MATCH": match, "DDEM_FULL_DISK_SKIP": str(skip)}
    if size_limit:
        env["DDEM_FILE_SIZE_LIMIT"] = str(size_limit)
    if "ASAN_OPTIONS" in os.environ:  # the shim comes before the sanitizer runtime
        env["ASAN_OPTIONS"] = os.environ["ASAN_OPTIONS"] + ":verify_asan_link_order=0"
    return env


def series_rows(path):
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        r.pop("wall_time")  # the one column that is not a result
    return rows


class FullDisk(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        # The uninterrupted run, for what restarts must reproduce.
        cls.reference = fresh("reference")
        code, err = run_ddem(["run", "scenario.yaml", "-q"], cls.reference)
        assert code == 0, err

    def assert_one_output_error(self, code, err, fragment, reason):
        errors = [line for line in err.splitlines() if line.startswith("ddem:")]
        self.assertEqual(code, 1, msg=err)
        self.assertEqual(len(errors), 1, msg=err)
        self.assertIn(fragment, errors[0])
        self.assertIn(reason, errors[0])

    def assert_left_clean(self, work):
        """No temporary file and no lock anywhere; every HDF5 and XDMF file reads whole."""
        for root, _, files in os.walk(os.path.join(work, "out")):
            for name in files:
                path = os.path.join(root, name)
                self.assertFalse(name.endswith(".tmp"), path)
                self.assertNotIn("lock", name, path)
                if name.endswith(".h5"):
                    with h5py.File(path, "r") as f:
                        self.assertGreater(len(f.keys()), 0, path)
                if name.endswith(".xdmf"):
                    ET.parse(path)  # raises on a truncated file

    def test_no_space_in_each_output(self):
        for name, match, skip, fragment in ENOSPC_CASES:
            with self.subTest(output=name):
                work = fresh("enospc_" + name)
                code, err = run_ddem(["run", "scenario.yaml", "-q"], work, shim_env(match, skip))
                self.assert_one_output_error(code, err, fragment, NO_SPACE)
                self.assert_left_clean(work)

    def test_previous_checkpoint_restarts_after_a_failed_one(self):
        # The second checkpoint (step 40) fails: the first (step 20) is kept and finishes the
        # run with the uninterrupted run's results.
        work = fresh("enospc_restart")
        code, err = run_ddem(["run", "scenario.yaml", "-q"], work,
                             shim_env("out/checkpoint.h5.tmp", 1))
        self.assert_one_output_error(code, err, "checkpoint", NO_SPACE)
        with h5py.File(os.path.join(work, "out", "checkpoint.h5"), "r") as f:
            self.assertEqual(int(f.attrs["step"]), 20)
        code, err = run_ddem(["run", "--restart", "out/checkpoint.h5", "-q"], work)
        self.assertEqual(code, 0, msg=err)
        self.assertEqual(series_rows(os.path.join(work, "out", "series.csv")),
                         series_rows(os.path.join(self.reference, "out", "series.csv")))

    def test_generated_specimen_on_a_full_disk(self):
        # ddem generate: an output failure too (exit 1, not the 2 of bad input), in either
        # format; the file is written as FILE.tmp and renamed once whole, so nothing is left.
        cases = [("specimen.csv", "cannot write particle file 'specimen.csv'"),
                 ("specimen.h5", "particle file 'specimen.h5' (its temporary copy removed): "
                                 "failed to write")]
        for name, fragment in cases:
            with self.subTest(file=name):
                work = fresh("enospc_generate_" + name.replace(".", "_"))
                code, err = run_ddem(["generate", "scenario.yaml", "--out", name], work,
                                     shim_env(name + ".tmp"))
                self.assert_one_output_error(code, err, fragment, NO_SPACE)
                self.assertEqual(sorted(os.listdir(work)), ["scenario.yaml"])

    def test_file_size_limit(self):
        # ulimit -f of 24 kB: the snapshots (15 kB) and the checkpoint (20 kB) fit, the growing
        # XDMF index or bond log does not; whichever fails first ends the run.
        work = fresh("efbig")
        code, err = run_ddem(["run", "scenario.yaml", "-q"], work,
                             shim_env("out/scenario.resolved.yaml.tmp", size_limit=24000))
        self.assert_one_output_error(code, err, "out/", "File too large")
        self.assert_left_clean(work)
        self.assertTrue(os.path.exists(os.path.join(work, "out", "snapshots",
                                                    "snap_000000000.h5")))


if __name__ == "__main__":
    ap = argparse.ArgumentParser(add_help=False)
    ap.add_argument("--shim", required=True)
    known, rest = ap.parse_known_args()
    SHIM = os.path.abspath(known.shim)
    sys.argv = [sys.argv[0]] + rest
    cli_common.main(sys.modules[__name__])
