#!/usr/bin/python3
"""Command-line tests of the ddem program: bad input gets one clear message and exit code 2,
overrides and outputs work, an unstable run stops cleanly with exit code 3 and intact output.

usage: test_cli.py --ddem PATH --mpiexec PATH --source DIR --work DIR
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

SMALL = """\
title: small cli test
specimen:
  lattice: {type: simple_cubic, counts: [3, 3, 4], radius: 1.0e-3}
material:
  density: 9899
  kn: 1.0e8
  kt_over_kn: 0.1
  xi_n: 1.3
  deformable: true
  E_p: 2.0e11
  nu_p: 0.33
sets:
  top: {layer: {axis: z, side: max}}
  bottom: {layer: {axis: z, side: min}}
constraints:
  - {set: bottom, fix: [x, y, z]}
loads:
  - {set: top, direction: [0, 0, -1], curve: [[0, 0], [2.0e-5, 1.0e3]]}
time: {end: 2.0e-5}
output: {directory: OUTDIR, snapshot_every: 100}
monitor:
  shortening: {top: top, bottom: bottom}
  probe: {id: 0}
"""


def run(args, np=1, cwd=None):
    env = cli_common.mpirun_env()
    cmd = [ARGS.mpiexec, "-n", str(np), "--oversubscribe", ARGS.ddem] + args
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=cwd, timeout=300)
    return p.returncode, p.stdout, p.stderr


class Cli(unittest.TestCase):
    def setUp(self):
        self.dir = os.path.join(ARGS.work, self.id().split(".")[-1])
        shutil.rmtree(self.dir, ignore_errors=True)
        os.makedirs(self.dir)

    def scenario(self, text=SMALL, name="s.yaml"):
        path = os.path.join(self.dir, name)
        with open(path, "w") as f:
            f.write(text.replace("OUTDIR", os.path.join(self.dir, "out")))
        return path

    def assert_input_error(self, args, *fragments, np=2):
        code, out, err = run(args, np=np)
        self.assertEqual(code, 2, msg=err)
        for frag in fragments:
            self.assertIn(frag, err)
        # One message on behalf of all ranks.
        self.assertEqual(err.count("ddem: error:"), 1, msg=err)
        return err

    def test_help_and_usage(self):
        code, out, _ = run(["--help"])
        self.assertEqual(code, 0)
        self.assertIn("usage: ddem run SCENARIO.yaml", out)
        self.assertEqual(run([])[0], 2)
        self.assertIn("unknown command 'frobnicate'", run(["frobnicate"])[2])
        self.assertIn("unknown option '--bogus'", run(["run", "x.yaml", "--bogus"])[2])

    def test_partition_plan(self):
        # `ddem partition --ranks P` on fewer ranks plans exactly the partition a P-rank run
        # makes: the same owned counts and edge cut (the same cell graph, the same METIS call).
        path = self.scenario()
        bigger = ["--set", "specimen.lattice.counts=[12, 10, 9]"]
        code, out, err = run(["run", path, "--set", "time.end=1e-9"] + bigger, np=3)
        self.assertEqual(code, 0, msg=err)
        owned = sorted(int(v) for v in re.search(r"owned per rank: ([\d ]+)", out).group(1).split())
        cut = int(re.search(r"edge cut (\d+)", out).group(1))
        for np in (1, 2):
            with self.subTest(np=np):
                code, plan, err = run(["partition", path, "--ranks", "3"] + bigger, np=np)
                self.assertEqual(code, 0, msg=err)
                self.assertIn("partition plan for 3 ranks (computed on %d): 1080 particles" % np,
                              plan)
                m = re.search(r"owned per rank:  min (\d+)  mean (\S+)  max (\d+)", plan)
                self.assertEqual((int(m.group(1)), int(m.group(3))), (owned[0], owned[-1]))
                self.assertAlmostEqual(float(m.group(2)), 360.0)
                self.assertEqual(int(re.search(r"edge cut (\d+) pairs", plan).group(1)), cut)
                self.assertIn("halo per step", plan)
        # --cell-particles 1: a particle-level graph, for comparison (a run's 256 per cell give
        # this lattice 64 cells per part, about 5.6 particles each): the same particles, another
        # partition.
        code, fine, err = run(["partition", path, "--ranks", "3", "--cell-particles", "1"] +
                              bigger, np=2)
        self.assertEqual(code, 0, msg=err)
        self.assertAlmostEqual(
            float(re.search(r"owned per rank:  min \d+  mean (\S+)", fine).group(1)), 360.0)
        self.assertNotEqual(fine.split("owned per rank")[1], plan.split("owned per rank")[1])
        self.assert_input_error(["partition", path], "partition needs --ranks P")
        self.assert_input_error(["partition", path, "--ranks", "0"], "--ranks: expected an integer")
        self.assert_input_error(["partition", path, "--ranks", "2", "--cell-particles", "0"],
                                "--cell-particles: expected an integer in [1, 1000000]")

    def test_partition_quality(self):
        # Issue 12: the coarse partition (METIS on cells of about 256 particles, then the
        # boundaries smoothed) needs at most 15% more ghosts per rank than a particle-level
        # METIS partition (--cell-particles 1), on the 216,000-particle lattice at 4 and 8
        # parts, and its work imbalance stays at most 1.05.
        path = os.path.join(ARGS.source, "examples", "scaling", "lattice_216k.yaml")
        ghosts = r"ghosts per rank: min \d+  mean (\S+)"
        for parts in ("4", "8"):
            with self.subTest(parts=parts):
                code, coarse, err = run(["partition", path, "--ranks", parts], np=2)
                self.assertEqual(code, 0, msg=err)
                code, fine, err = run(["partition", path, "--ranks", parts,
                                       "--cell-particles", "1"], np=2)
                self.assertEqual(code, 0, msg=err)
                g_coarse = float(re.search(ghosts, coarse).group(1))
                g_fine = float(re.search(ghosts, fine).group(1))
                self.assertLessEqual(g_coarse, 1.15 * g_fine, coarse + fine)
                self.assertLessEqual(float(re.search(r"imbalance (\S+)", coarse).group(1)), 1.05)

    def test_command_help(self):
        # Each command's usage and options on stdout, exit 0, on any rank count (rank 0 prints).
        options = {
            "run": ["--set", "--restart", "--quiet", "-- PETSc options"],
            "stability": ["--set", "--csv", "--iterations"],
            "generate": ["--out", "--set", "--gap-tolerance", "--quiet"],
            "stats": ["--gap-tolerance", "--cylinder", "--box", "--bounding-cylinder"],
            "analyze": ["--range", "--strain", "--json"],
            "partition": ["--ranks", "--cell-particles", "--set"],
        }
        for command, names in options.items():
            for args, np in (([command, "--help"], 2), ([command, "-h"], 1),
                             (["help", command], 1), ([command, "x.yaml", "--help"], 1)):
                with self.subTest(args=args):
                    code, out, err = run(args, np=np)
                    self.assertEqual(code, 0, msg=err)
                    self.assertTrue(out.startswith("usage: ddem " + command + " "), msg=out)
                    self.assertEqual(out.count("usage: ddem"), 1, msg=out)  # rank 0 only
                    for name in names + ["--help"]:
                        self.assertIn(name, out)
                    self.assertNotIn("error", err)
        # After "--" the arguments are PETSc's: no help there.
        code, _, err = run(["run", os.path.join(self.dir, "nope.yaml"), "--", "--help"])
        self.assertEqual(code, 2, msg=err)
        self.assertIn("cannot open scenario file", err)
        # The general usage names the per-command help.
        self.assertIn("ddem COMMAND --help", run(["--help"])[1])

    def test_version(self):
        code, out, err = run(["--version"], np=2)
        self.assertEqual(code, 0, msg=err)
        first = out.splitlines()[0]
        self.assertRegex(first, r"^ddem \d+\.\d+\.\d+ \(git \S+\)$")
        self.assertEqual(out.count("ddem "), 1, msg=out)  # rank 0 only
        for field in ("compiler", "build type", "flags", "MPI", "PETSc"):
            self.assertIn("  " + field + " ", out)
        # The git description and build type are the ones the build was configured with
        # (build/generated/ddem/version.hpp beside the program).
        header = os.path.join(os.path.dirname(os.path.abspath(ARGS.ddem)), "generated", "ddem",
                              "version.hpp")
        if os.path.exists(header):
            with open(header) as f:
                text = f.read()
            define = lambda name: text.split("#define %s \"" % name)[1].split("\"")[0]
            self.assertEqual(first, "ddem %s (git %s)" % (define("DDEM_VERSION"),
                                                        define("DDEM_GIT_DESCRIBE")))
            self.assertIn("  build type  %s\n" % define("DDEM_BUILD_TYPE"), out)
        elif shutil.which("git"):
            p = subprocess.run(["git", "-C", ARGS.source, "rev-parse", "--short", "HEAD"],
                               capture_output=True, text=True)
            if p.returncode == 0:
                self.assertIn(p.stdout.strip()[:7], first)

    def test_missing_file(self):
        self.assert_input_error(["run", os.path.join(self.dir, "nope.yaml")],
                                "cannot open scenario file", "nope.yaml")

    def test_unknown_key(self):
        path = self.scenario(SMALL.replace("  kn: 1.0e8", "  kn: 1.0e8\n  stiffnes: 3"))
        self.assert_input_error(["run", path], "s.yaml:", "material.stiffnes", "unknown key")

    def test_wrong_type_and_ranges(self):
        path = self.scenario()
        self.assert_input_error(["run", path, "--set", "material.density=heavy"],
                                "material.density", "expected a number in [1e-30, 1e30]")
        self.assert_input_error(["run", path, "--set", "material.nu_p=0.5"],
                                "material.nu_p", "(-1, 0.5)")
        self.assert_input_error(["run", path, "--set", "material.E_p=0"], "material.E_p",
                                "[1e-30, 1e30]")
        self.assert_input_error(["run", path, "--set", "specimen.lattice.radius=-1"],
                                "specimen.lattice.radius", "[1e-30, 1e30]")
        # Subnormal and absurd physical values, refused naming the key.
        self.assert_input_error(["run", path, "--set", "material.density=1e-320"],
                                "material.density", "[1e-30, 1e30]")
        self.assert_input_error(["run", path, "--set", "specimen.lattice.radius=5e-324"],
                                "specimen.lattice.radius", "[1e-30, 1e30]")
        self.assert_input_error(["run", path, "--set", "material.E_p=1e300"], "material.E_p",
                                "[1e-30, 1e30]")
        self.assert_input_error(["run", path, "--set", "lagged.relaxation=0"],
                                "lagged.relaxation", "(0, 1]")
        for bad in ["0", "1", "-1e-8", "tight"]:
            self.assert_input_error(["run", path, "--set", "scheme=converged", "--set",
                                     f"converged.tolerance={bad}"],
                                    "converged.tolerance", "expected a number in (0, 1)")

    def test_converged_scheme(self):
        path = self.scenario()
        self.assert_input_error(["run", path, "--set", "scheme=converged",
                                 "--set", "material.deformable=false"],
                                "key 'scheme'", "nothing to converge")
        # PETSc option values of the wrong type or range are bad input: exit 2, one message
        # naming the option, refused before anything is written.
        for option, value, fragment in [
                ("-ddem_jacobian_lag", "abc", "PETSc option -ddem_jacobian_lag"),
                ("-ddem_affine_ksponly", "maybe", "PETSc option -ddem_affine_ksponly"),
                ("-ddem_affine_cg", "maybe", "PETSc option -ddem_affine_cg"),
                ("-ddem_snes_rtol", "abc", "given: -ddem_snes_rtol abc"),
                ("-ddem_snes_rtol", "2", "PETSc option -ddem_snes_rtol 2: expected a number in "
                 "[0, 1)"),
                ("-ddem_pc_type", "gamg", "PETSc option -ddem_pc_type gamg"),
                # needs the operator's transpose, which the contact operator has not
                ("-ddem_ksp_type", "ibcgs", "PETSc option -ddem_ksp_type ibcgs: the Krylov"),
                # needs left preconditioning: found on a stand-in matrix before the run
                ("-ddem_ksp_type", "cg", "PETSc option -ddem_ksp_type cg: the Krylov")]:
            out_dir = os.path.join(self.dir, "refused_" + option.lstrip("-"))
            self.assert_input_error(["run", path, "--set", "scheme=converged", "--set",
                                     f"output.directory={out_dir}", "--", option, value],
                                    fragment)
            self.assertFalse(os.path.exists(out_dir), option)
        # PETSc options under the ddem_ prefix reach the solver; its statistics reach the series.
        code, out, err = run(["run", path, "--set", "scheme=converged", "--quiet", "--",
                              "-ddem_snes_type", "anderson"], np=2)
        self.assertEqual(code, 0, msg=err)
        with open(os.path.join(self.dir, "out", "series.csv")) as f:
            rows = list(csv.DictReader(f))
        self.assertGreater(max(float(r["solver_function_evals"]) for r in rows), 0)
        # converged.tolerance is the solves' rtol, -ddem_snes_rtol overrides it; summary.txt
        # says which is in use, and a looser one takes fewer linear iterations.
        def solves(extra, name):
            out_dir = os.path.join(self.dir, name)
            code, out, err = run(["run", path, "--set", "scheme=converged", "--quiet",
                                  "--set", f"output.directory={out_dir}"] + extra, np=2)
            self.assertEqual(code, 0, msg=err)
            with open(os.path.join(out_dir, "summary.txt")) as f:
                text = f.read()
            its = float(re.search(r"strain solves: \S+ residual evaluations, (\S+) linear", text)
                        .group(1))
            used = re.search(r"strain solve tolerance: (\S+) of \|\|F\(eps_prev\)\|\| \((\S+)\)",
                             text)
            with open(os.path.join(out_dir, "scenario.resolved.yaml")) as f:
                resolved = f.read()
            return its, used.group(1), used.group(2), resolved
        its_default, tol, source, resolved = solves([], "tolerance_default")
        self.assertEqual((tol, source), ("1e-10", "converged.tolerance"))
        def resolved_tolerance(text):
            return float(re.search(r"\nconverged:\n(?:  .*\n)*?  tolerance: (\S+)\n", text).group(1))
        self.assertEqual(resolved_tolerance(resolved), 1e-10)
        its_loose, tol, source, resolved = solves(["--set", "converged.tolerance=1e-4"],
                                                  "tolerance_loose")
        self.assertEqual((tol, source), ("0.0001", "converged.tolerance"))
        self.assertEqual(resolved_tolerance(resolved), 1e-4)
        self.assertLess(its_loose, its_default)
        its_petsc, tol, source, _ = solves(["--", "-ddem_snes_rtol", "1e-4"], "tolerance_petsc")
        self.assertEqual((tol, source), ("0.0001", "-ddem_snes_rtol"))
        self.assertEqual(its_petsc, its_loose)
        # A solve that cannot converge stops the run with SNES's reason and advice: Newton
        # (the affine shortcut off) stops at its iteration limit...
        unreachable = ["-ddem_snes_atol", "1e-300", "-ddem_snes_rtol", "1e-300",
                       "-ddem_snes_stol", "0"]
        code, out, err = run(["run", path, "--set", "scheme=converged", "--quiet",
                              "--overwrite", "--", "-ddem_affine_ksponly", "false",
                              "-ddem_snes_max_it", "1"] + unreachable, np=2)
        self.assertEqual(code, 3, msg=err)
        self.assertIn("nonlinear solve failed", err)
        self.assertIn("DIVERGED_MAX_IT", err)
        self.assertEqual(err.count("ddem: error:"), 1)
        # ...and the affine step's linear solve at its own (-ddem_ksp_max_it).
        code, out, err = run(["run", path, "--set", "scheme=converged", "--quiet",
                              "--overwrite", "--", "-ddem_ksp_max_it", "5"] + unreachable, np=2)
        self.assertEqual(code, 3, msg=err)
        self.assertIn("DIVERGED_LINEAR_SOLVE (affine step, KSP DIVERGED_ITS after 5 iterations)",
                      err)
        self.assertEqual(err.count("ddem: error:"), 1)

    def test_bad_override(self):
        path = self.scenario()
        self.assert_input_error(["run", path, "--set", "material.kn"], "expected path.to.key=value")

    def test_time_step_above_critical(self):
        path = self.scenario()
        err = self.assert_input_error(["run", path, "--set", "time.dt=1e-6"], "time.dt",
                                      "critical time step", "force_dt")
        code, out, err = run(["run", path, "--set", "time.dt=1e-7", "--set", "time.force_dt=true",
                              "--set", "time.end=1e-6", "--quiet"])
        self.assertEqual(code, 0, msg=err)

    def test_run_writes_outputs(self):
        path = self.scenario()
        code, out, err = run(["run", path, "--set", "material.kt_over_kn=0.2"], np=2)
        self.assertEqual(code, 0, msg=err)
        self.assertIn("particles 36 on 2 ranks", out)
        self.assertIn("shortening Delta H", out)
        od = os.path.join(self.dir, "out")
        for f in ["scenario.resolved.yaml", "series.csv", "particles.xdmf", "summary.txt"]:
            self.assertTrue(os.path.isfile(os.path.join(od, f)), f)
        snaps = os.listdir(os.path.join(od, "snapshots"))
        self.assertTrue(any(s.endswith(".h5") for s in snaps))
        self.assertFalse(any(s.endswith(".tmp") for s in snaps))
        with open(os.path.join(od, "scenario.resolved.yaml")) as f:
            resolved = f.read()
        self.assertIn("kt_over_kn: 0.2", resolved)
        with open(os.path.join(od, "series.csv")) as f:
            rows = list(csv.reader(f))
        header = rows[0]
        for col in ["time", "applied_load", "shortening", "probe_ux", "kinetic_energy",
                    "elastic_energy", "energy_ratio", "bonds_broken", "wall_time"]:
            self.assertIn(col, header)
        self.assertGreater(len(rows), 10)
        self.assertTrue(all(len(r) == len(header) for r in rows))
        self.assertAlmostEqual(float(rows[-1][header.index("applied_load")]), 9 * 1.0e3, delta=1.0)
        # The resolved scenario runs as it is (every key explicit).
        code, out, err = run(["run", os.path.join(od, "scenario.resolved.yaml"), "--quiet",
                              "--set", "output.directory=" + os.path.join(self.dir, "again")])
        self.assertEqual(code, 0, msg=err)
        # Plotting script produces PNGs.
        p = subprocess.run(["/usr/bin/python3", os.path.join(ARGS.source, "scripts/plot_series.py"),
                            od, "--out", os.path.join(self.dir, "plots")],
                           capture_output=True, text=True)
        self.assertEqual(p.returncode, 0, msg=p.stderr)
        self.assertTrue(any(f.endswith(".png") for f in os.listdir(os.path.join(self.dir, "plots"))))

    def test_stability_command(self):
        path = self.scenario(SMALL.replace("counts: [3, 3, 4]", "counts: [6, 6, 8]"))
        out_csv = os.path.join(self.dir, "stability.csv")
        code, out, err = run(["stability", path, "--csv", out_csv], np=2)
        self.assertEqual(code, 0, msg=err)
        self.assertIn("spectral radius of the lagged iteration matrix", out)
        self.assertIn("Eq. B15", out)
        with open(out_csv) as f:
            row = next(csv.DictReader(f))
        rho, b15 = float(row["spectral_radius"]), float(row["b15"])
        self.assertGreater(rho, 0.5 * b15)
        self.assertLessEqual(rho, b15 * (1 + 1e-6))
        self.assertAlmostEqual(float(row["E_p_min_stable"]), 2.0e11 * rho, delta=1e-6 * 2.0e11)
        self.assertIn("--iterations", run(["stability", path, "--iterations", "x"])[2])
        self.assert_input_error(["stability", path, "--set", "material.deformable=false"],
                                "material.deformable", "expected true")

    def test_petsc_options_warned_when_unused(self):
        path = self.scenario()
        code, out, err = run(["run", path, "--quiet", "--", "-snes_monitor"])
        self.assertEqual(code, 0, msg=err)
        self.assertIn("PETSc options are not used by the lagged scheme", err)

    def test_unstable_run_stops_cleanly(self):
        # Lagged scheme well beyond Eq. B16: 3 kn (1 + nu) / (pi E rho) = 1.3. (A block this
        # small has fewer contacts per particle than the infinite lattice of Appendix B, so
        # it needs more than 1.1 to diverge.)
        path = self.scenario(SMALL.replace("E_p: 2.0e11", "E_p: 9.77e10")
                             .replace("counts: [3, 3, 4]", "counts: [6, 6, 8]")
                             .replace("time: {end: 2.0e-5}", "time: {end: 1.0e-4}"))
        code, out, err = run(["run", path], np=2)
        self.assertEqual(code, 3, msg=err)
        self.assertIn("unstable at step", err)
        self.assertIn("Eq. B16", err)
        self.assertEqual(err.count("ddem: error:"), 1)
        with open(os.path.join(self.dir, "out", "series.csv")) as f:
            rows = list(csv.reader(f))
        self.assertTrue(all(len(r) == len(rows[0]) for r in rows))

    def test_generate_and_stats(self):
        text = SMALL.replace(
            "  lattice: {type: simple_cubic, counts: [3, 3, 4], radius: 1.0e-3}",
            "  packing:\n"
            "    cylinder: {diameter: 0.012, height: 0.012}\n"
            "    radius: {distribution: normal, mean: 1.0e-3, cov: 0.2, min: 0.5e-3, max: 1.8e-3}\n"
            "    porosity: 0.4")
        path = self.scenario(text)
        h5 = os.path.join(self.dir, "p.h5")
        code, out, err = run(["generate", path, "--out", h5, "--gap-tolerance", "0.05"], np=2)
        self.assertEqual(code, 0, msg=err)
        self.assertIn("Coordination number, n_c", out)
        self.assertIn("cylinder D = 12 mm", out)
        self.assertEqual(out.count("ddem generate:"), 1)  # rank 0 only
        n = int(out.split("Number of particles, N_p")[1].split()[0])
        self.assertIn("wrote %d particles to %s" % (n, h5), out)
        # stats of the file in the same cylinder repeats the porosity; CSV export via generate.
        code, out2, err = run(["stats", h5, "--cylinder", "0.012", "0.012"])
        self.assertEqual(code, 0, msg=err)
        porosity = lambda text: text.split("Porosity, e")[1].split()[0]
        self.assertEqual(porosity(out2), porosity(out))
        csv_path = os.path.join(self.dir, "p.csv")
        code, out3, err = run(["generate", path, "--out", csv_path, "--quiet"])
        self.assertEqual(code, 0, msg=err)
        with open(csv_path) as f:
            self.assertEqual(len(f.read().splitlines()), n + 1)
        self.assertIn("on 2 ranks)", out)
        # The packing generated on 3 ranks is the one of 1 rank, digit for digit (%.17g).
        csv3 = os.path.join(self.dir, "p3.csv")
        code, out4, err = run(["generate", path, "--out", csv3, "--quiet"], np=3)
        self.assertEqual(code, 0, msg=err)
        self.assertIn("on 3 ranks)", out4)
        rows = lambda p: [l for l in open(p).read().splitlines() if not l.startswith("#")]
        self.assertEqual(rows(csv3), rows(csv_path))
        # The statistics are reductions over the slices with exact sums: every figure is the
        # same on 1 and 3 ranks (the table after the title line, which names the rank count),
        # for `generate` and for `stats` reading the file by slices.
        table = lambda text: text.split("\n", 1)[1].rsplit("wrote", 1)[0]
        self.assertEqual(table(out4), table(out3))
        stats_out = []
        for np in (1, 3):
            code, out5, err = run(["stats", h5, "--bounding-cylinder", "--gap-tolerance", "0.2"],
                                  np=np)
            self.assertEqual(code, 0, msg=err)
            self.assertEqual(out5.count("ddem stats:"), 1)
            stats_out.append(out5)
        self.assertEqual(stats_out[0], stats_out[1])
        self.assertIn("Number of particles, N_p                %d" % n, stats_out[0])
        self.assertFalse([f for f in os.listdir(self.dir) if f.endswith(".tmp")])
        # Errors: one message, exit code 2.
        self.assert_input_error(["stats", os.path.join(self.dir, "nope.h5")],
                                "cannot open particle file", "nope.h5")
        self.assert_input_error(["generate", path], "--out")
        self.assert_input_error(["stats", h5, "--cylinder", "0.01"], "--cylinder needs")
        self.assert_input_error(["generate", path, "--out", h5, "--set",
                                 "specimen.packing.porosity=2"],
                                "specimen.packing.porosity", "(0, 1)")


if __name__ == "__main__":
    cli_common.main(sys.modules[__name__])
