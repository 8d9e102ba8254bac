#!/usr/bin/python3
"""Output directories owned by one run (docs/running.md, "Output directories"), through mpirun
as a user runs ddem: a second run into a directory in use exits 2 at once; a fresh run into a
directory holding another run's files exits 2 unless --overwrite, which removes only the files
ddem writes; a stale lock is reported with its path; a restart from a checkpoint of another run,
or with nothing left to run, exits 2 having changed nothing; the run id is the same in
summary.txt, scenario.resolved.yaml and checkpoint.h5.

usage: test_run_directory.py --ddem PATH --mpiexec PATH --source DIR --work DIR
"""
import hashlib
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import unittest

import cli_common
import h5py

ARGS = None


def command(args, np):
    return [ARGS.mpiexec, "-n", str(np), "--oversubscribe", ARGS.ddem] + args


def run(args, np=1):
    p = subprocess.run(command(args, np), capture_output=True, text=True,
                       env=cli_common.mpirun_env(), timeout=600)
    return p.returncode, p.stdout, p.stderr


def tree(path):
    """Every file below path: relative name -> (size, mtime_ns, sha256); the state to compare."""
    out = {}
    for root, dirs, files in os.walk(path):
        for name in dirs + files:
            full = os.path.join(root, name)
            st = os.lstat(full)
            digest = ""
            if os.path.isfile(full):
                with open(full, "rb") as f:
                    digest = hashlib.sha256(f.read()).hexdigest()
            out[os.path.relpath(full, path)] = (st.st_size, st.st_mtime_ns, digest)
    return out


def errors(stderr):
    return [line for line in stderr.splitlines() if line.startswith("ddem: error:")]


class RunDirectory(unittest.TestCase):
    def setUp(self):
        self.dir = os.path.join(ARGS.work, self.id().split(".")[-1])
        shutil.rmtree(self.dir, ignore_errors=True)
        os.makedirs(self.dir)

    def scenario(self, out, t_end="2.0e-4", every=20):
        return [os.path.join(ARGS.source, "tests", "data", "plate_crush.yaml"),
                "--set", "output.directory=" + out, "--set", "time.end=" + t_end,
                "--set", "checkpoint.every=%d" % every,
                "--set", "specimen.lattice.counts=[5, 4, 7]", "--quiet"]

    def long_scenario(self, out):
        """A run that stays busy for as long as a test needs it: time.end 1 s, and neither the
        plate nor the load (the plate crushes the specimen and a loaded particle that breaks
        off runs away, both unstable within a few thousand steps: the run would end, and free
        its directory, in the middle of the test)."""
        return self.scenario(out, "1.0", 0) + ["--set", "walls=[]", "--set", "loads=[]"]

    def assert_refused(self, result, fragment):
        code, _, err = result
        self.assertEqual(code, 2, err)
        self.assertEqual(len(errors(err)), 1, err)
        self.assertIn(fragment, errors(err)[0])

    def finished_run(self, name, np=1, t_end="2.0e-4"):
        out = os.path.join(self.dir, name)
        code, _, err = run(["run"] + self.scenario(out, t_end), np)
        self.assertEqual(code, 0, err)
        return out

    def test_run_id_recorded_everywhere(self):
        out = self.finished_run("a")
        with open(os.path.join(out, "scenario.resolved.yaml")) as f:
            first = f.readline()
        self.assertTrue(first.startswith("# ddem run id: "), first)
        run_id = first.split(":", 1)[1].strip()
        self.assertEqual(len(run_id), 16)
        with open(os.path.join(out, "summary.txt")) as f:
            self.assertIn("run id " + run_id, f.read())
        with h5py.File(os.path.join(out, "checkpoint.h5"), "r") as f:
            stored = f.attrs["run_id"]
            self.assertEqual(stored.decode() if isinstance(stored, bytes) else stored, run_id)
        self.assertFalse(os.path.exists(os.path.join(out, ".ddem.lock")), "lock not released")
        other = self.finished_run("b")
        with open(os.path.join(other, "scenario.resolved.yaml")) as f:
            self.assertNotEqual(f.readline(), first, "two runs with the same id")

    def test_second_run_into_a_directory_in_use(self):
        out = os.path.join(self.dir, "busy")
        job = subprocess.Popen(command(["run"] + self.long_scenario(out), 2),
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               env=cli_common.mpirun_env(), start_new_session=True)
        lock = os.path.join(out, ".ddem.lock")
        try:
            deadline = time.time() + 120
            while not os.path.exists(os.path.join(out, "series.csv")) and time.time() < deadline:
                time.sleep(0.05)
            self.assertTrue(os.path.exists(lock), "the first run holds no lock")
            resolved = os.path.join(out, "scenario.resolved.yaml")
            with open(resolved) as f:
                owner = f.read()
            # A fresh run, with or without --overwrite: refused, the first run's files kept.
            self.assert_refused(run(["run"] + self.scenario(out), 2), "is in use by another run")
            self.assert_refused(run(["run"] + self.scenario(out) + ["--overwrite"]),
                                "is in use by another run")
            with open(resolved) as f:
                self.assertEqual(f.read(), owner)
            self.assertTrue(os.path.exists(os.path.join(out, "snapshots", "snap_000000000.h5")))
            self.assertEqual(job.poll(), None, "the first run was disturbed")
        finally:
            job.send_signal(signal.SIGUSR1)  # mpirun forwards it to the ranks
            _, err = job.communicate(timeout=300)
        self.assertEqual(job.returncode, 4, err)
        self.assertFalse(os.path.exists(lock), "the stopped run left its lock")

    def test_signal_during_start_up(self):
        # SIGTERM as soon as the process catches it (SigCgt in /proc: the handler of main's first
        # line, before MPI_Init and the set-up): the run stops after its first step with a
        # checkpoint, status 4, instead of dying without one.
        out = os.path.join(self.dir, "early")
        job = subprocess.Popen([ARGS.ddem, "run"] + self.long_scenario(out),
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               env=cli_common.mpirun_env())
        deadline = time.time() + 60
        caught = False
        while not caught and time.time() < deadline and job.poll() is None:
            try:
                with open("/proc/%d/status" % job.pid) as f:
                    mask = [line for line in f if line.startswith("SigCgt:")][0].split()[1]
                caught = (int(mask, 16) >> (signal.SIGTERM - 1)) & 1 == 1
            except (OSError, IndexError):
                pass
        self.assertTrue(caught, "the process never caught SIGTERM")
        job.send_signal(signal.SIGTERM)
        _, err = job.communicate(timeout=300)
        self.assertEqual(job.returncode, 4, err)
        self.assertIn("stopped by SIGTERM at step 1 ", err)
        with h5py.File(os.path.join(out, "checkpoint.h5"), "r") as f:
            self.assertEqual(int(f.attrs["step"]), 1)

    def test_stale_lock_reported_with_its_path(self):
        out = self.finished_run("stale")
        lock = os.path.join(out, ".ddem.lock")
        ck = os.path.join(out, "checkpoint.h5")
        # A lock of another host cannot be judged: refused, nothing changed.
        with open(lock, "w") as f:
            f.write("1 elsewhere.example 0123456789abcdef\n")
        before = tree(out)
        result = run(["run", "--restart", ck, "--set", "time.end=4.0e-4", "--quiet"], 2)
        self.assert_refused(result, "is in use by another run")
        self.assertIn(lock, result[2])
        self.assertEqual(tree(out), before)
        # A lock of a process that is gone on this host (one that has just ended, as after a
        # SIGKILL): reported with its path and taken over.
        gone = subprocess.Popen(["true"])
        gone.wait()
        with open(lock, "w") as f:
            f.write("%d %s 0123456789abcdef\n" % (gone.pid, socket.gethostname()))
        code, _, err = run(["run", "--restart", ck, "--set", "time.end=4.0e-4", "--quiet"], 2)
        self.assertEqual(code, 0, err)
        self.assertIn("removed the stale lock '%s'" % lock, err)
        self.assertEqual(err.count("stale lock"), 1, err)
        self.assertFalse(os.path.exists(lock))

    def test_fresh_run_into_another_runs_directory(self):
        out = self.finished_run("old")
        before = tree(out)
        self.assert_refused(run(["run"] + self.scenario(out), 2), "holds the files of another run")
        self.assertEqual(tree(out), before)

    def test_overwrite_removes_only_ddems_files(self):
        out = self.finished_run("over", t_end="3.0e-4")
        old_snaps = set(os.listdir(os.path.join(out, "snapshots")))
        for rel in ("notes.txt", os.path.join("snapshots", "mine.txt"),
                    os.path.join("sub", "data.csv")):
            os.makedirs(os.path.dirname(os.path.join(out, rel)), exist_ok=True)
            with open(os.path.join(out, rel), "w") as f:
                f.write("the user's own file\n")
        code, _, err = run(["run"] + self.scenario(out, "1.0e-4", 0) + ["--overwrite"], 2)
        self.assertEqual(code, 0, err)
        for rel in ("notes.txt", os.path.join("snapshots", "mine.txt"),
                    os.path.join("sub", "data.csv")):
            with open(os.path.join(out, rel)) as f:
                self.assertEqual(f.read(), "the user's own file\n")
        new_snaps = set(os.listdir(os.path.join(out, "snapshots"))) - {"mine.txt"}
        with open(os.path.join(out, "series.csv")) as f:
            steps = [float(r.split(",")[1]) for r in f.read().splitlines()[1:]]
        # Only the new run's snapshots and rows: its last step is below the old run's.
        last = int(max(steps))
        self.assertEqual(max(int(s[5:14]) for s in new_snaps), last)
        self.assertTrue(max(int(s[5:14]) for s in old_snaps) > last)
        self.assertFalse(os.path.exists(os.path.join(out, "checkpoint.h5")),
                         "the old run's checkpoint survived")

    def test_restart_from_a_foreign_checkpoint(self):
        a = self.finished_run("a")
        b = self.finished_run("b")
        shutil.copy(os.path.join(b, "checkpoint.h5"), os.path.join(a, "checkpoint.h5"))
        before = tree(a)
        self.assert_refused(run(["run", "--restart", os.path.join(a, "checkpoint.h5"),
                                 "--set", "time.end=4.0e-4", "--quiet"], 2),
                            "it belongs to run")
        self.assertEqual(tree(a), before)
        # Its own directory continues it; so does an empty new one.
        code, _, err = run(["run", "--restart", os.path.join(b, "checkpoint.h5"),
                            "--set", "time.end=3.0e-4", "--quiet"], 2)
        self.assertEqual(code, 0, err)
        fresh = os.path.join(self.dir, "fresh")
        code, _, err = run(["run", "--restart", os.path.join(b, "checkpoint.h5"), "--set",
                            "time.end=4.0e-4", "--set", "output.directory=" + fresh, "--quiet"])
        self.assertEqual(code, 0, err)

    def test_restart_with_nothing_left_changes_nothing(self):
        out = self.finished_run("done")
        before = tree(out)
        ck = os.path.join(out, "checkpoint.h5")
        self.assert_refused(run(["run", "--restart", ck, "--quiet"], 2), "nothing is left to run")
        self.assert_refused(run(["run", "--restart", ck, "--set", "time.end=1.0e-5",
                                 "--quiet"], 2), "key 'time.end'")
        self.assertEqual(tree(out), before)


if __name__ == "__main__":
    cli_common.main(sys.modules[__name__])
