#!/usr/bin/python3
"""`ddem check SCENARIO` (issue 14 item 5): validates without running or writing anything and
prints the resolved scenario, the particle count, the time step, the step count and the memory
and wall-time estimates, whose numbers must follow from the printed parts (the documented
formulas); bad input exits 2 with one message, like `run`.

usage: test_check.py --ddem PATH --mpiexec PATH --source DIR --work DIR
"""
import math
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
# docs/performance.md (single-rank medians) and docs/schemes.md, as ddem check --help states.
COST_RIGID_US, COST_DEFORMABLE_US = 0.16, 0.21


def example(name):
    return os.path.join(os.path.abspath(ARGS.source), "examples", "simple_cubic", name)


def check(*args, ranks=None, cwd=None):
    cmd = [os.path.abspath(ARGS.ddem), "check", *args]
    if ranks:
        cmd = [ARGS.mpiexec, "-n", str(ranks), "--oversubscribe", *cmd]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=cwd,
                          env=cli_common.mpirun_env())


def parse(stdout):
    """The numbers of the estimate lines."""
    num = r"([0-9.e+-]+)"
    out = {}
    m = re.search(r"particles +(\d+), bonds (\d+), contacts (\d+)", stdout)
    out["particles"], out["bonds"], out["contacts"] = map(int, m.groups())
    m = re.search(rf"time step +{num} s \(.*critical estimate {num} s\)", stdout)
    out["dt"], out["critical"] = map(float, m.groups())
    m = re.search(rf"steps +(\d+) to time.end = {num} s", stdout)
    out["steps"], out["end"] = int(m.group(1)), float(m.group(2))
    m = re.search(rf"memory per rank +{num} (kB|MB|GB) on (\d+) ranks? \(busiest: (\d+) owned "
                  rf"\+ (\d+) ghost particles x (\d+) B, {num} contacts x (\d+) B\)", stdout)
    scale = {"kB": 1e3, "MB": 1e6, "GB": 1e9}[m.group(2)]
    out["memory"] = float(m.group(1)) * scale
    out["ranks"], out["owned"], out["ghosts"], out["particle_bytes"] = map(int, m.groups()[2:6])
    out["rank_contacts"], out["contact_bytes"] = float(m.group(7)), int(m.group(8))
    m = re.search(rf"wall time +{num} (s|min|h) on (\d+) ranks? \({num} particle-steps x "
                  rf"{num} us", stdout)
    out["wall"] = float(m.group(1)) * {"s": 1, "min": 60, "h": 3600}[m.group(2)]
    out["particle_steps"], out["cost_us"] = float(m.group(4)), float(m.group(5))
    return out


class Check(unittest.TestCase):
    def test_rigid_example(self):
        cwd = os.path.join(ARGS.work, "cwd")
        shutil.rmtree(cwd, ignore_errors=True)
        os.makedirs(cwd)
        out_dir = os.path.join(ARGS.work, "never_written")
        proc = check(example("rigid.yaml"), "--set", f"output.directory={out_dir}", ranks=2,
                     cwd=cwd)
        self.assertEqual(proc.returncode, 0, proc.stderr)
        # Nothing written: neither the output directory nor any file where it ran.
        self.assertFalse(os.path.exists(out_dir))
        self.assertEqual(os.listdir(cwd), [])
        # The resolved scenario first, as YAML.
        import yaml
        resolved = yaml.safe_load(proc.stdout[:proc.stdout.index("ddem check:")])
        self.assertEqual(resolved["specimen"]["lattice"]["counts"], [9, 9, 20])
        self.assertEqual(resolved["output"]["directory"], out_dir)
        v = parse(proc.stdout)
        self.assertEqual(v["particles"], 9 * 9 * 20)
        # Bonds of a simple-cubic lattice: its nearest-neighbour pairs along x, y and z.
        nx, ny, nz = 9, 9, 20
        self.assertEqual(v["bonds"], (nx - 1) * ny * nz + nx * (ny - 1) * nz + nx * ny * (nz - 1))
        self.assertAlmostEqual(v["dt"] / v["critical"], 0.8, delta=1e-5)  # time.safety 0.8
        self.assertEqual(v["steps"], math.ceil(v["end"] / v["dt"] - 1e-6))
        self.assertEqual(v["ranks"], 2)
        self.assertGreaterEqual(v["owned"] + v["ghosts"], v["particles"] / 2)
        memory = ((v["owned"] + v["ghosts"]) * v["particle_bytes"] +
                  v["rank_contacts"] * v["contact_bytes"])
        self.assertAlmostEqual(v["memory"] / memory, 1, delta=0.002)
        self.assertAlmostEqual(v["cost_us"], COST_RIGID_US)
        self.assertAlmostEqual(v["particle_steps"] / (v["particles"] * v["steps"]), 1, delta=1e-3)
        self.assertAlmostEqual(v["wall"] / (v["particle_steps"] * v["cost_us"] * 1e-6 / 2), 1,
                               delta=0.01)

    def test_ranks_and_cost(self):
        one = parse(check(example("deformable_E2.0e11.yaml"), "-q").stdout)
        self.assertEqual(one["ranks"], 1)
        self.assertEqual(one["ghosts"], 0)
        self.assertAlmostEqual(one["cost_us"], COST_DEFORMABLE_US)
        proc = check(example("deformable_E2.0e11.yaml"), "-q", "--ranks", "4", "--cost", "1.5")
        self.assertEqual(proc.returncode, 0, proc.stderr)
        self.assertNotIn("specimen:", proc.stdout)  # -q: no resolved scenario
        four = parse(proc.stdout)
        self.assertEqual(four["ranks"], 4)
        self.assertGreater(four["ghosts"], 0)
        self.assertLess(four["memory"], one["memory"])
        # The busiest rank holds at least the mean share.
        self.assertGreaterEqual(four["owned"] + four["ghosts"], one["particles"] / 4)
        self.assertAlmostEqual(four["cost_us"], 1.5)
        self.assertAlmostEqual(four["wall"] / (four["particle_steps"] * 1.5e-6 / 4), 1, delta=0.01)

    def test_bad_input(self):
        cases = [
            (["--ranks", "0", example("rigid.yaml")], "--ranks: expected an integer"),
            (["--cost", "-1", example("rigid.yaml")], "--cost: expected a number > 0"),
            ([], "check needs a scenario file"),
            ([example("rigid.yaml"), "--set", "time.safty=0.5"], "did you mean 'safety'?"),
            ([example("rigid.yaml"), "--set", "time.dt=1.0e-3"], "critical time step"),
            ([os.path.join(ARGS.work, "missing.yaml")], "cannot open scenario file"),
        ]
        for args, fragment in cases:
            with self.subTest(args=args):
                proc = check(*args, ranks=2)
                self.assertEqual(proc.returncode, 2, proc.stderr)
                errors = [l for l in proc.stderr.splitlines() if l.startswith("ddem: error:")]
                self.assertEqual(len(errors), 1, proc.stderr)
                self.assertIn(fragment, errors[0])


if __name__ == "__main__":
    cli_common.main(sys.modules[__name__])
