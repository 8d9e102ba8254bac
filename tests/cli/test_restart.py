#!/usr/bin/python3
"""Checkpoint, restart and fault tests of the ddem program, through mpirun as a user runs it:
a run stopped by SIGTERM or SIGUSR1 (as schedulers do) or killed with SIGKILL in the middle
of writing a checkpoint continues with `ddem run --restart` on another rank count and ends in the same
bits as the uninterrupted run; damaged checkpoints and forbidden overrides get one clear
message; an unstable run keeps its last good checkpoint.

usage: test_restart.py --ddem PATH --mpiexec PATH --source DIR --work DIR
"""
import csv
import os
import shutil
import signal
import subprocess
import sys
import time
import unittest

import cli_common
import h5py
import numpy as np

ARGS = None

UNSTABLE = """\
specimen:
  lattice: {type: simple_cubic, counts: [6, 6, 8], radius: 1.0e-3}
material: {density: 9899, kn: 1.0e8, kt_over_kn: 0.1, xi_n: 1.3, deformable: true,
           E_p: 9.77e10, nu_p: 0.33}
sets:
  top: {layer: {axis: z, side: max}}
  bottom: {layer: {axis: z, side: min}}
constraints: [{set: bottom, fix: [x, y, z]}]
loads: [{set: top, direction: [0, 0, -1], curve: [[0, 0], [2.0e-5, 1.0e3]]}]
time: {end: 1.0e-4}
output: {directory: OUTDIR, progress: false}
checkpoint: {every: 20}
"""


def env():
    return cli_common.mpirun_env()


def command(args, np):
    return [ARGS.mpiexec, "-n", str(np), "--oversubscribe", ARGS.ddem] + args


def run(args, np=1):
    p = subprocess.run(command(args, np), capture_output=True, text=True, env=env(), timeout=600)
    return p.returncode, p.stdout, p.stderr


def final_snapshot(out_dir):
    snaps = sorted(f for f in os.listdir(os.path.join(out_dir, "snapshots")) if f.endswith(".h5"))
    return os.path.join(out_dir, "snapshots", snaps[-1])


def sorted_state(path):
    """Every dataset of a snapshot, rows in id order."""
    with h5py.File(path, "r") as f:
        order = np.argsort(f["id"][:])
        fields = [k for k in f if k not in ("connectivity", "xdmf")]  # xdmf/: a group
        return {k: f[k][:][order] for k in fields}, float(f.attrs["time"])


def running(pid):
    """True while the process exists and is not a zombie (which can no longer write)."""
    try:
        with open("/proc/%d/stat" % pid) as f:
            return f.read().rsplit(")", 1)[1].split()[0] not in ("Z", "X")
    except (OSError, IndexError):
        return False


class Restart(unittest.TestCase):
    def setUp(self):
        self.dir = os.path.join(ARGS.work, self.id().split(".")[-1])
        shutil.rmtree(self.dir, ignore_errors=True)
        os.makedirs(self.dir)

    def scenario(self, name, t_end="2.0e-4", every=0, nx=5):
        """tests/data/plate_crush.yaml with this test's output directory and options."""
        out = os.path.join(self.dir, name)
        args = [os.path.join(ARGS.source, "tests", "data", "plate_crush.yaml"),
                "--set", "output.directory=" + out, "--set", "time.end=" + t_end,
                "--set", "checkpoint.every=%d" % every,
                "--set", "specimen.lattice.counts=[%d, 4, 7]" % nx]
        return args, out

    def assert_same_bits(self, out_a, out_b):
        a, ta = sorted_state(final_snapshot(out_a))
        b, tb = sorted_state(final_snapshot(out_b))
        self.assertEqual(ta, tb)
        for k in a:
            self.assertTrue(a[k].shape == b[k].shape and a[k].tobytes() == b[k].tobytes(),
                            "dataset %s differs between %s and %s" % (k, out_a, out_b))

    def start(self, args, np, extra_env=None):
        # Own process group, so that the whole job (mpirun and its ranks) can be killed.
        e = env()
        e.update(extra_env or {})
        return subprocess.Popen(command(args, np), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True, env=e, start_new_session=True)

    def wait_for_rows(self, out, rows):
        deadline = time.time() + 120
        series = os.path.join(out, "series.csv")
        while time.time() < deadline:
            if os.path.exists(series):
                with open(series) as f:
                    if sum(1 for _ in f) > rows:
                        return
            time.sleep(0.02)
        self.fail("the run did not get going")

    def rank_pids(self, job):
        """The ddem processes below mpirun (its descendants; they get sessions of their own)."""
        parent, argv0 = {}, {}
        for entry in os.listdir("/proc"):
            if not entry.isdigit():
                continue
            try:
                with open("/proc/%s/status" % entry) as f:
                    ppid = next(int(l.split()[1]) for l in f if l.startswith("PPid:"))
                with open("/proc/%s/cmdline" % entry, "rb") as f:
                    argv0[int(entry)] = f.read().split(b"\0")[0].decode(errors="replace")
                parent[int(entry)] = ppid
            except (OSError, StopIteration, ValueError):
                pass

        def below_job(pid):
            while pid in parent and pid > 1:
                pid = parent[pid]
                if pid == job.pid:
                    return True
            return False
        return [pid for pid in parent if argv0.get(pid) == ARGS.ddem and below_job(pid)]

    def test_signals_then_restart_on_other_rank_counts(self):
        ref_path, ref_out = self.scenario("reference")
        code, _, err = run(["run"] + ref_path, np=2)
        self.assertEqual(code, 0, msg=err)
        with open(os.path.join(ref_out, "summary.txt")) as f:
            self.assertNotIn("broken 0,", f.read())  # the run must break bonds
        path, out = self.scenario("stopped")
        ck = os.path.join(out, "checkpoint.h5")

        # 1. SIGTERM to every rank, as SLURM delivers it to the tasks of a job step. (mpirun
        # itself answers SIGTERM by killing the job after 1 s; see the README.)
        job = self.start(["run"] + path, np=4)
        self.wait_for_rows(out, 30)
        ranks = self.rank_pids(job)
        self.assertEqual(len(ranks), 4)
        for pid in ranks:
            os.kill(pid, signal.SIGTERM)
        _, err = job.communicate(timeout=300)
        self.assertIn("stopped by SIGTERM at step", err)
        self.assertIn("ddem run --restart " + ck, err)
        with h5py.File(ck, "r") as f:
            first_stop = int(f.attrs["step"])
            self.assertEqual(int(f.attrs["ranks"]), 4)

        # 2. Continue on 2 ranks; SIGUSR1 to mpirun, which forwards it to the ranks.
        job = self.start(["run", "--restart", ck], np=2)
        deadline = time.time() + 120
        while time.time() < deadline:  # until the continued run has written a new row
            try:  # the file is being rewritten and appended to: tolerate a partial view
                with open(os.path.join(out, "series.csv")) as f:
                    last = f.read().splitlines()[-1]
                if int(float(last.split(",")[1])) > first_stop + 60:
                    break
            except (IndexError, ValueError, OSError):
                pass
            time.sleep(0.02)
        os.kill(job.pid, signal.SIGUSR1)
        _, err = job.communicate(timeout=300)
        self.assertEqual(job.returncode, 4, msg=err)
        self.assertIn("stopped by SIGUSR1 at step", err)
        with h5py.File(ck, "r") as f:
            second_stop = int(f.attrs["step"])
            self.assertEqual(int(f.attrs["ranks"]), 2)
        self.assertGreater(second_stop, first_stop)

        # 3. To the end on 1 rank: the uninterrupted 2-rank run's bits.
        code, stdout, err = run(["run", "--restart", ck], np=1)
        self.assertEqual(code, 0, msg=err)
        self.assertIn("restarted from step %d" % second_stop, stdout)
        self.assert_same_bits(ref_out, out)
        # The series continues without a gap or a duplicate.
        with open(os.path.join(out, "series.csv")) as f:
            steps = [int(float(line.split(",")[1])) for line in list(f)[1:]]
        self.assertEqual(steps, sorted(set(steps)))
        with open(os.path.join(ref_out, "series.csv")) as f:
            self.assertEqual(len(steps), sum(1 for _ in f) - 1)

        # A checkpoint at the end continues further (time.end may grow on a restart), 1 -> 2.
        code, _, err = run(["run", "--restart", ck, "--set", "time.end=2.2e-4", "--set",
                            "checkpoint.every=500"], np=2)
        self.assertEqual(code, 0, msg=err)

    def test_sigkill_while_writing_a_checkpoint_keeps_the_previous_one(self):
        # Big enough and checkpointed often enough that writes are caught in the act.
        ref_path, ref_out = self.scenario("reference", t_end="1.0e-4", nx=16)
        code, _, err = run(["run"] + ref_path, np=1)
        self.assertEqual(code, 0, msg=err)
        path, out = self.scenario("killed", t_end="1.0e-4", every=3, nx=16)
        ck = os.path.join(out, "checkpoint.h5")
        caught = False
        for attempt in range(5):
            shutil.rmtree(out, ignore_errors=True)
            job = self.start(["run"] + path, np=2)
            deadline = time.time() + 60
            while time.time() < deadline and job.poll() is None:
                if os.path.exists(ck) and os.path.exists(ck + ".tmp"):
                    # The ranks have sessions of their own: killing mpirun's group alone leaves
                    # them running (and writing checkpoints into `out`) for a while.
                    ranks = self.rank_pids(job)
                    os.killpg(job.pid, signal.SIGKILL)
                    for pid in ranks:
                        try:
                            os.kill(pid, signal.SIGKILL)
                        except ProcessLookupError:
                            pass
                    caught = True
                    break
            job.communicate(timeout=60)
            if caught:  # nothing of the killed job may touch `out` any more
                gone = time.time() + 30
                while any(running(pid) for pid in ranks):
                    self.assertLess(time.time(), gone, "the killed ranks did not exit")
                    time.sleep(0.05)
            if caught:
                break
        self.assertTrue(caught, "never saw a checkpoint being written")
        # The previous checkpoint is whole: it restarts (2 -> 4 ranks) to the reference bits.
        code, _, err = run(["run", "--restart", ck], np=4)
        self.assertEqual(code, 0, msg=err)
        self.assert_same_bits(ref_out, out)

    def test_bad_checkpoints_and_overrides(self):
        path, out = self.scenario("short", t_end="2.0e-5", every=100)
        code, _, err = run(["run"] + path, np=2)
        self.assertEqual(code, 0, msg=err)
        ck = os.path.join(out, "checkpoint.h5")

        def one_error(args, *fragments):
            code, _, err = run(args, np=2)
            self.assertEqual(code, 2, msg=err)
            self.assertEqual(err.count("ddem: error:"), 1, msg=err)
            for frag in fragments:
                self.assertIn(frag, err)

        truncated = os.path.join(self.dir, "truncated.h5")
        with open(ck, "rb") as f:
            data = f.read()
        with open(truncated, "wb") as f:
            f.write(data[: len(data) // 3])
        one_error(["run", "--restart", truncated], truncated, "truncated")
        one_error(["run", "--restart", final_snapshot(out)], "not a ddem checkpoint")
        one_error(["run", "--restart", path[0]], "is not an HDF5 file")
        one_error(["run", "--restart", os.path.join(self.dir, "none.h5")], "does not exist")
        one_error(["run", "--restart", ck, "--set", "material.kn=2e8"], "material.kn",
                  "cannot change on a restart")
        one_error(["run", path[0], "--restart", ck], "not both")
        one_error(["run", "--restart", ck, "--set", "checkpoint.every=-1"], "checkpoint.every")

    def test_a_restart_may_go_on_with_the_other_scheme(self):
        # Lagged to a checkpoint, then converged from it (into a new directory), then that run's
        # checkpoint continued without --set: the converged scheme stays; auto is refused.
        path, out = self.scenario("lagged_first", t_end="1.0e-5", every=100)
        code, _, err = run(["run"] + path + ["--set", "scheme=lagged"], np=2)
        self.assertEqual(code, 0, msg=err)
        ck = os.path.join(out, "checkpoint.h5")
        with h5py.File(ck, "r") as f:
            step = int(f.attrs["step"])
        conv = os.path.join(self.dir, "converged_after")
        code, _, err = run(["run", "--restart", ck, "--set", "scheme=converged",
                            "--set", "time.end=1.5e-5", "--set", "output.directory=" + conv],
                           np=2)
        self.assertEqual(code, 0, msg=err)
        with open(os.path.join(conv, "summary.txt")) as f:
            summary = f.read()
        self.assertIn("scheme converged (from step %d, the restart's; the checkpoint's run used "
                      "the lagged scheme)" % step, summary)
        with open(os.path.join(conv, "scenario.resolved.yaml")) as f:
            self.assertIn("\nscheme: converged\n", f.read())

        def solver_evals(directory):
            with open(os.path.join(directory, "series.csv")) as f:
                rows = list(csv.DictReader(f))
            return {int(r["step"]): float(r["solver_function_evals"]) for r in rows}

        after = solver_evals(conv)
        self.assertTrue(after and all(s > step for s in after), after)
        self.assertTrue(all(e >= 1 for e in after.values()), "converged steps solve: %s" % after)
        self.assertTrue(all(e == 0 for e in solver_evals(out).values()), "the lagged run")
        code, _, err = run(["run", "--restart", os.path.join(conv, "checkpoint.h5"),
                            "--set", "time.end=2.0e-5"], np=1)
        self.assertEqual(code, 0, msg=err)
        later = solver_evals(conv)
        self.assertTrue(all(later[s] >= 1 for s in later if s > max(after)), later)
        with open(os.path.join(conv, "summary.txt")) as f:
            self.assertNotIn("the checkpoint's run used", f.read())
        code, _, err = run(["run", "--restart", ck, "--set", "scheme=auto",
                            "--set", "output.directory=" + os.path.join(self.dir, "auto")], np=2)
        self.assertEqual(code, 2, msg=err)
        self.assertEqual(err.count("ddem: error:"), 1, msg=err)
        self.assertIn("the scenario asks for auto", err)

    def test_checksums_refuse_flipped_bytes_edits_and_nan(self):
        # Issue 16: a flipped byte in any dataset, an edited stored scenario and NaN positions
        # are a damaged file: exit 2, one message naming the file and the dataset.
        path, out = self.scenario("checksum", t_end="2.0e-5", every=100)
        code, _, err = run(["run"] + path, np=2)
        self.assertEqual(code, 0, msg=err)
        ck = os.path.join(out, "checkpoint.h5")
        bad = os.path.join(self.dir, "damaged.h5")

        def refused(name, np):
            code, _, err = run(["run", "--restart", bad], np=np)
            self.assertEqual(code, 2, msg=err)
            self.assertEqual(err.count("ddem: error:"), 1, msg=err)
            for frag in (bad, "dataset '%s'" % name, "checksum"):
                self.assertIn(frag, err)

        for k, name in enumerate(["particles/mass", "particles/torque", "particles/strain",
                                  "contacts/d0", "scenario"]):
            shutil.copyfile(ck, bad)
            with h5py.File(bad, "r") as f:
                offset = f[name].id.get_offset()
            with open(bad, "r+b") as f:
                f.seek(offset + 3)
                byte = f.read(1)[0]
                f.seek(offset + 3)
                f.write(bytes([byte ^ 0x04]))
            refused(name, 1 + k % 3)
        # The stored scenario edited in place (kn doubled), and a NaN position.
        shutil.copyfile(ck, bad)
        with h5py.File(bad, "r+") as f:
            text = f["scenario"][()].tobytes()
            self.assertIn(b"kn: 1e+08", text)
            edited = text.replace(b"kn: 1e+08", b"kn: 3e+08", 1)
            f["scenario"][...] = np.frombuffer(edited, dtype=np.uint8)
        refused("scenario", 2)
        shutil.copyfile(ck, bad)
        with h5py.File(bad, "r+") as f:
            f["particles/x"][0, 1] = np.nan
        refused("particles/x", 4)

    def test_unstable_run_keeps_its_last_good_checkpoint(self):
        # The lagged scheme beyond Eq. B16 (3 kn (1 + nu) / (pi E rho) = 1.3): the particle
        # strains oscillate with growing amplitude. The energy check stops it early, on every
        # rank at the same step, after a few good checkpoints.
        path = os.path.join(self.dir, "unstable.yaml")
        out = os.path.join(self.dir, "unstable")
        with open(path, "w") as f:
            f.write(UNSTABLE.replace("OUTDIR", out))
        code, _, err = run(["run", path], np=2)
        self.assertEqual(code, 3, msg=err)
        self.assertEqual(err.count("ddem: error:"), 1, msg=err)
        for frag in ["unstable at step", "particle strain energy", "Fastest particles: id",
                     "critical estimate", "Eq. B16"]:
            self.assertIn(frag, err)
        unstable_step = int(err.split("unstable at step ")[1].split()[0])
        # Caught while the motion is still small: long before any particle moves half a
        # radius per step (which happens at step 88 here).
        self.assertLess(unstable_step, 70)
        ck = os.path.join(out, "checkpoint.h5")
        with h5py.File(ck, "r") as f:
            ck_step = int(f.attrs["step"])
            self.assertTrue(np.all(np.isfinite(f["particles/x"][:])))
        self.assertLess(ck_step, unstable_step)
        self.assertGreaterEqual(ck_step, 20)
        self.assertFalse(os.path.exists(ck + ".tmp"))
        # The series is intact up to the last good row.
        with open(os.path.join(out, "series.csv")) as f:
            rows = [line.split(",") for line in f]
        self.assertTrue(all(len(r) == len(rows[0]) for r in rows))


if __name__ == "__main__":
    cli_common.main(sys.modules[__name__])
