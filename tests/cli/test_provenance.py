#!/usr/bin/python3
"""Provenance in every output (issue 14 item 3): a short run of the Section 5.1 example on 2
ranks (with --set overrides and a PETSc option), then summary.txt's provenance block, the
provenance_* root attributes of every .h5 file of the run (snapshots, checkpoint,
broken_bonds.h5) and of a specimen written by `ddem generate`, and the `provenance:` section of
scenario.resolved.yaml: every field present and plausible, the same in every file, the commit
equal to `git rev-parse HEAD` when the source is a git checkout. Then the resolved scenario runs
again and `ddem check` reads it (the reader ignores the section).

usage: test_provenance.py --ddem PATH --mpiexec PATH --source DIR --work DIR
"""
import datetime
import glob
import os
import re
import shutil
import subprocess
import sys
import unittest

import cli_common

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..",
                                "scripts"))

ARGS = None
RANKS = 2
KEYS = ["version", "git_describe", "commit", "dirty", "compiler", "build_type", "cxx_flags",
        "mpi", "petsc", "hdf5", "metis", "command_line", "overrides", "petsc_options", "ranks",
        "hosts", "start_time", "end_time", "scheme"]
SETS = ["time.end=3.0e-6", "output.snapshot_every=20", "checkpoint.every=30",
        "output.progress=false"]
PETSC = ["-ddem_snes_rtol", "1e-9"]
ISO = "%Y-%m-%dT%H:%M:%SZ"


def parse_time(text):
    return datetime.datetime.strptime(text, ISO).replace(tzinfo=datetime.timezone.utc)


def git_head(source):
    """HEAD of the source checkout, or None if it is not one (a tarball)."""
    try:
        out = subprocess.run(["git", "-C", source, "rev-parse", "HEAD"], capture_output=True,
                             text=True, timeout=30)
    except OSError:
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def summary_block(path):
    """The provenance block of summary.txt as {key: value}; overrides as a list."""
    with open(path) as f:
        lines = f.read().splitlines()
    start = lines.index("provenance:")
    out, key = {}, None
    for line in lines[start + 1:]:
        if line.startswith("    --set "):
            out[key].append(line[len("    --set "):])
            continue
        m = re.match(r"^  ([a-z0-9_]+):(?: (.*))?$", line)
        if not m:
            break
        key = m.group(1)
        out[key] = [] if key == "overrides" else (m.group(2) or "")
    return out


def h5_block(path):
    """The provenance_* root attributes of an HDF5 file, the prefix removed."""
    import h5py
    with h5py.File(path, "r") as f:
        out = {}
        for name, value in f.attrs.items():
            if name.startswith("provenance_"):
                if isinstance(value, bytes):
                    value = value.decode()
                elif hasattr(value, "item"):
                    value = value.item()
                out[name[len("provenance_"):]] = value
    return out


class Provenance(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.out = os.path.join(ARGS.work, "run")
        shutil.rmtree(cls.out, ignore_errors=True)
        cls.scenario = os.path.join(ARGS.source, "examples", "simple_cubic",
                                    "deformable_E2.0e11.yaml")
        sets = SETS + [f"output.directory={cls.out}"]
        cmd = [ARGS.mpiexec, "-n", str(RANKS), "--oversubscribe", ARGS.ddem, "run", cls.scenario]
        for s in sets:
            cmd += ["--set", s]
        cmd += ["--quiet", "--", *PETSC]
        cls.sets = sets
        cls.before = datetime.datetime.now(datetime.timezone.utc).replace(microsecond=0)
        cls.proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300,
                                  env=cli_common.mpirun_env())
        cls.after = datetime.datetime.now(datetime.timezone.utc)
        assert cls.proc.returncode == 0, cls.proc.stderr
        cls.summary = summary_block(os.path.join(cls.out, "summary.txt"))

    def check_plausible(self, p, where, ranks=RANKS, sets=None, petsc=True):
        """Every key present with a value that fits what the run was."""
        sets = self.sets if sets is None else sets
        for key in KEYS:
            self.assertIn(key, p, f"{where}: no {key}")
        self.assertRegex(p["version"], r"^\d+\.\d+\.\d+$", where)
        self.assertIn(p["dirty"], ("yes", "no"), where)
        self.assertRegex(p["commit"], r"^[0-9a-f]{40}$", where)
        self.assertTrue(p["git_describe"].endswith("-dirty") == (p["dirty"] == "yes"), where)
        head = git_head(ARGS.source)
        if head is not None:
            self.assertEqual(p["commit"], head, f"{where}: commit is not git rev-parse HEAD "
                             "(rebuild after committing)")
        self.assertRegex(p["compiler"], r"^\S+ \d+\.\d+", where)
        self.assertIn(p["build_type"], ("Release", "Debug", "RelWithDebInfo", "MinSizeRel",
                                        "none"), where)
        self.assertIn("-std=c++20", p["cxx_flags"], where)
        self.assertIn("MPI", p["mpi"], where)
        for lib in ("petsc", "hdf5", "metis"):
            self.assertRegex(p[lib], r"^\d+\.\d+\.\d+$", f"{where}: {lib}")
        overrides = p["overrides"]
        if isinstance(overrides, str):
            overrides = overrides.split("\n") if overrides else []
        self.assertEqual(overrides, sets, where)
        for s in sets:
            self.assertIn(f"--set {s}", p["command_line"], where)
        self.assertIn(os.path.basename(ARGS.ddem), p["command_line"], where)
        if petsc:
            self.assertEqual(p["petsc_options"], " ".join(PETSC), where)
        self.assertEqual(int(p["ranks"]), ranks, where)
        counts = re.findall(r"(\S+) \((\d+) ranks?\)", p["hosts"])
        self.assertTrue(counts, f"{where}: hosts '{p['hosts']}'")
        self.assertEqual(sum(int(n) for _, n in counts), ranks, where)
        start = parse_time(p["start_time"])
        self.assertTrue(self.before <= start <= self.after, f"{where}: start {start}")
        if p["end_time"]:
            self.assertTrue(start <= parse_time(p["end_time"]) <= self.after, where)

    def test_summary(self):
        self.check_plausible(self.summary, "summary.txt")
        self.assertTrue(self.summary["end_time"], "summary.txt has no end time")

    def test_every_h5_file(self):
        files = glob.glob(os.path.join(self.out, "**", "*.h5"), recursive=True)
        names = {os.path.relpath(f, self.out) for f in files}
        self.assertIn("checkpoint.h5", names)
        self.assertIn("broken_bonds.h5", names)
        self.assertGreaterEqual(len([n for n in names if n.startswith("snapshots/")]), 2)
        for path in files:
            where = os.path.relpath(path, self.out)
            p = h5_block(path)
            self.check_plausible(p, where)
            written = parse_time(p["written_time"])
            self.assertTrue(parse_time(p["start_time"]) <= written <= self.after, where)
            for key in KEYS:
                if key not in ("end_time", "overrides", "ranks"):
                    self.assertEqual(str(p[key]), self.summary[key], f"{where}: {key}")

    def test_resolved_scenario(self):
        from ddem.scenario import read_scenario
        path = os.path.join(self.out, "scenario.resolved.yaml")
        doc = read_scenario(path)
        p = doc["provenance"]
        self.check_plausible(p, "scenario.resolved.yaml")
        for key in KEYS:
            if key != "overrides":
                self.assertEqual(str(p[key]), self.summary[key], f"resolved: {key}")
        # It runs again as it is (the reader ignores the section), and ddem check reads it.
        again = os.path.join(ARGS.work, "again")
        shutil.rmtree(again, ignore_errors=True)
        proc = subprocess.run([ARGS.ddem, "run", path, "--set", f"output.directory={again}",
                               "--set", "time.end=1.0e-6", "--quiet"], capture_output=True,
                              text=True, timeout=300, env=cli_common.mpirun_env())
        self.assertEqual(proc.returncode, 0, proc.stderr)
        second = read_scenario(os.path.join(again, "scenario.resolved.yaml"))["provenance"]
        self.assertEqual(second["ranks"], 1)
        self.assertEqual(second["overrides"], [f"output.directory={again}", "time.end=1.0e-6"])
        proc = subprocess.run([ARGS.ddem, "check", path, "--quiet"], capture_output=True,
                              text=True, timeout=300, env=cli_common.mpirun_env())
        self.assertEqual(proc.returncode, 0, proc.stderr)
        self.assertIn("is valid", proc.stdout)

    def test_reference_only_at_its_time(self):
        # The example's reference is for its own time.end (1.2e-3 s): a shortened run says so
        # instead of printing an error against it; a reference given for the run's end compares.
        with open(os.path.join(self.out, "summary.txt")) as f:
            text = f.read()
        self.assertIn("shortening Delta H (m)", text)
        self.assertEqual(text.count("reference at t=0.0012 s not reached"), 2, text)
        self.assertNotIn("error ", text.split("provenance:")[0])
        out = os.path.join(ARGS.work, "at_reference")
        shutil.rmtree(out, ignore_errors=True)
        proc = subprocess.run([ARGS.ddem, "run", self.scenario, "--quiet", "--set",
                               f"output.directory={out}", "--set", "time.end=2.0e-6", "--set",
                               "reference.time=2.0e-6"], capture_output=True, text=True,
                              timeout=300, env=cli_common.mpirun_env())
        self.assertEqual(proc.returncode, 0, proc.stderr)
        with open(os.path.join(out, "summary.txt")) as f:
            text = f.read()
        self.assertRegex(text, r"shortening Delta H \(m\) +computed \S+ +reference 2\.783000e-03 "
                         r"+error [+-]\d")
        self.assertNotIn("not reached", text)

    def test_generated_specimen(self):
        spec = os.path.join(ARGS.work, "specimen.h5")
        if os.path.exists(spec):
            os.remove(spec)
        before = datetime.datetime.now(datetime.timezone.utc).replace(microsecond=0)
        proc = subprocess.run([ARGS.ddem, "generate", self.scenario, "--out", spec, "--set",
                               "time.end=1.0e-6", "--quiet"], capture_output=True, text=True,
                              timeout=300, env=cli_common.mpirun_env())
        self.assertEqual(proc.returncode, 0, proc.stderr)
        p = h5_block(spec)
        saved = self.before
        try:
            type(self).before = before
            self.after = datetime.datetime.now(datetime.timezone.utc)
            self.check_plausible(p, "generated specimen", ranks=1, sets=["time.end=1.0e-6"],
                                 petsc=False)
        finally:
            type(self).before = saved
        self.assertIn("generate", p["command_line"])


if __name__ == "__main__":
    cli_common.main(sys.modules[__name__])
