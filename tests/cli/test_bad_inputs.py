#!/usr/bin/python3
"""Bad-input corpus: every file in tests/cli/bad_inputs/*.yaml is one case. Its first line is
`# expect: <fragment>`; an optional second line `# args: <ddem arguments>` replaces the default
`run {case}` ({case} is the file, {dir} the corpus folder, also in the fragment). Each case runs at
2 MPI ranks and must exit with status 2 and exactly one `ddem: error:` line on stderr, containing
the fragment, and write nothing: its working directory (where the default output.directory
lies) stays empty and the corpus folder unchanged. Also: a scenario that is a FIFO, and a lattice
of 10^9 particles under `ulimit -v` (refused before anything is allocated); particle files and
checkpoints that are FIFOs or devices (refused without blocking) and particle files over the
size cap (refused from their size, before a byte is read).

usage: test_bad_inputs.py --ddem PATH --mpiexec PATH --source DIR --work DIR
"""
import concurrent.futures
import glob
import os
import resource
import shlex
import shutil
import subprocess
import sys
import unittest

import cli_common

ARGS = None
# Ranks of every ddem run: 2, so that "one message, not one per rank" is checked; the sanitizer
# build sets 1 (DDEM_BAD_INPUT_RANKS): there the error paths' memory is what is checked, and each
# sanitised rank costs seconds to start.
RANKS = int(os.environ.get("DDEM_BAD_INPUT_RANKS", "2"))

# The cases this corpus must hold (a missing file fails the test, so none is lost silently).
REQUIRED = [
    "unknown_key", "wrong_type", "negative_radius_lattice", "negative_radius_csv",
    "nu_p_too_large", "E_p_not_positive", "missing_particle_file", "missing_scenario_file",
    "empty_particle_set", "dt_above_critical", "load_curve_not_increasing", "csv_non_numeric",
    "csv_column_count", "duplicate_key", "bad_yaml_syntax", "undefined_set", "converged_rigid",
    "overlap_beyond_bond_tolerance", "malformed_hdf5_particle_file", "truncated_checkpoint",
    "did_you_mean", "check_did_you_mean",
    # issue 16: integer and float edges, bounded resources, output paths, strictness
    "step_count_overflow", "step_count_overflow_dt", "far_away_particle",
    "lattice_too_many_particles", "generate_too_many_particles", "max_particles_lowered",
    "huge_skin", "subnormal_density", "output_directory_is_file", "output_directory_under_file",
    "snapshots_is_file", "checkpoint_directory_missing", "checkpoint_is_directory",
    "scenario_is_device", "stability_csv_unwritable", "generate_out_unwritable",
    "stats_cylinder_and_box", "stats_huge_coordinates", "str_tag_number", "unknown_tag_number",
    "garbage_value_clipped",
    # run-start checks name file:line: key; the candidate-pair cap
    "set_ids_out_of_range", "probe_id_out_of_range", "candidate_pairs_over_cap",
    "macro_walls_not_facing", "bond_tolerance_too_wide",
]



def corpus_dir():
    return os.path.join(ARGS.source, "tests", "cli", "bad_inputs")


def read_case(path):
    """(fragment, argument list) from the case file's header comments."""
    with open(path, encoding="utf-8") as f:
        lines = f.read().splitlines()
    first = lines[0] if lines else ""
    if not first.startswith("# expect: ") or not first[len("# expect: "):].strip():
        raise ValueError(path + ": first line must be '# expect: <message fragment>'")
    fragment = first[len("# expect: "):].strip().replace("{dir}", corpus_dir())
    args = "run {case}"
    if len(lines) > 1 and lines[1].startswith("# args: "):
        args = lines[1][len("# args: "):]
    argv = [a.replace("{case}", path).replace("{dir}", corpus_dir()) for a in shlex.split(args)]
    return fragment, argv


def run_ddem(argv, cwd, limit_bytes=None):
    env = cli_common.mpirun_env()
    cmd = [ARGS.mpiexec, "-n", str(RANKS), "--oversubscribe", ARGS.ddem] + argv
    # AddressSanitizer reserves terabytes of address space for its shadow memory, so it cannot
    # start under ulimit -v: in the sanitizer build the same cap is its resident-memory limit.
    sanitized = "ASAN_OPTIONS" in env
    if limit_bytes and sanitized:
        env["ASAN_OPTIONS"] += ":hard_rss_limit_mb=%d" % (limit_bytes >> 20)

    def cap():  # ulimit -v for mpirun and the ranks it starts
        resource.setrlimit(resource.RLIMIT_AS, (limit_bytes, limit_bytes))

    p = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=cwd, timeout=300,
                       preexec_fn=cap if limit_bytes and not sanitized else None)
    return p.returncode, p.stderr


def corpus_state():
    """Every file of the corpus folder with its size and modification time."""
    out = {}
    for root, dirs, files in os.walk(corpus_dir()):
        for name in dirs + files:
            st = os.lstat(os.path.join(root, name))
            out[os.path.relpath(os.path.join(root, name), corpus_dir())] = (st.st_size,
                                                                            st.st_mtime_ns)
    return out


class BadInputs(unittest.TestCase):
    def cases(self):
        return sorted(glob.glob(os.path.join(corpus_dir(), "*.yaml")))

    def test_corpus_is_complete(self):
        names = {os.path.splitext(os.path.basename(p))[0] for p in self.cases()}
        self.assertEqual(sorted(set(REQUIRED) - names), [], "cases missing from the corpus")

    def test_each_case_fails_with_its_message(self):
        cases = self.cases()
        self.assertGreaterEqual(len(cases), len(REQUIRED))
        corpus_before = corpus_state()

        def attempt(path):
            name = os.path.splitext(os.path.basename(path))[0]
            fragment, argv = read_case(path)
            # Its own, empty working directory: a refused run writes nothing there.
            work = os.path.join(ARGS.work, name)
            shutil.rmtree(work, ignore_errors=True)
            os.makedirs(work)
            return (name, fragment, work) + run_ddem(argv, work)

        # Three cases at a time: a refused run is mostly mpirun's start-up and shut-down, which
        # wait more than they compute; the checks below go in corpus order.
        with concurrent.futures.ThreadPoolExecutor(max_workers=3) as pool:
            outcomes = list(pool.map(attempt, cases))
        for name, fragment, work, code, err in outcomes:
            with self.subTest(case=name):
                errors = [line for line in err.splitlines() if line.startswith("ddem: error:")]
                self.assertEqual(code, 2, msg=err)
                self.assertEqual(len(errors), 1, msg=err)
                self.assertIn(fragment, errors[0])
                self.assertEqual(os.listdir(work), [], "a refused run wrote files")
        self.assertEqual(corpus_state(), corpus_before, "a refused run changed the corpus")

    def test_scenario_fifo_does_not_block(self):
        work = os.path.join(ARGS.work, "fifo")
        shutil.rmtree(work, ignore_errors=True)
        os.makedirs(work)
        fifo = os.path.join(work, "scenario.yaml")
        os.mkfifo(fifo)
        # Nobody writes to the FIFO: a blocking open would hang until the timeout.
        code, err = run_ddem(["run", fifo], work)
        self.assertEqual(code, 2, msg=err)
        self.assertIn("not a regular file", err)

    def test_lattice_count_refused_under_memory_cap(self):
        # 10^9 particles would need far more than the 2 GB address space allowed here: the count
        # is refused before anything is allocated (exit 2, not an out-of-memory failure).
        case = os.path.join(corpus_dir(), "lattice_too_many_particles.yaml")
        work = os.path.join(ARGS.work, "memory_cap")
        shutil.rmtree(work, ignore_errors=True)
        os.makedirs(work)
        for argv in (["run", case], ["generate", case, "--out", "specimen.csv"]):
            with self.subTest(command=argv[0]):
                code, err = run_ddem(argv, work, limit_bytes=2 << 30)
                self.assertEqual(code, 2, msg=err)
                self.assertIn("expected at most 1e+08", err)
        self.assertEqual(os.listdir(work), [])

    def special_file_case(self, name, make):
        """Work directory `name` holding scenario.yaml, whose specimen.file is made by `make`."""
        work = os.path.join(ARGS.work, name)
        shutil.rmtree(work, ignore_errors=True)
        os.makedirs(work)
        target = make(work)
        scenario = os.path.join(work, "scenario.yaml")
        with open(os.path.join(corpus_dir(), "empty_particle_set.yaml"), encoding="utf-8") as f:
            text = f.read().replace("file: empty_particle_set.csv", "file: " + target)
        with open(scenario, "w", encoding="utf-8") as f:
            f.write(text)
        return work, scenario

    def assert_refused(self, argv, work, fragment, keep):
        """Exit 2, one error line holding `fragment`, and no file in `work` but `keep`."""
        code, err = run_ddem(argv, work)
        errors = [line for line in err.splitlines() if line.startswith("ddem: error:")]
        self.assertEqual(code, 2, msg=err)
        self.assertEqual(len(errors), 1, msg=err)
        self.assertIn(fragment, errors[0])
        self.assertEqual(sorted(os.listdir(work)), sorted(keep), "a refused run wrote files")

    def test_particle_file_fifo_or_device_does_not_block(self):
        # Nobody writes to the FIFO: an open for reading would block until the timeout.
        def fifo(work):
            os.mkfifo(os.path.join(work, "particles.csv"))
            return "particles.csv"
        for name, make in (("particle_fifo", fifo), ("particle_device", lambda w: "/dev/zero")):
            with self.subTest(file=name):
                work, scenario = self.special_file_case(name, make)
                keep = os.listdir(work)
                self.assert_refused(["run", scenario], work, "not a regular file", keep)

    def test_stats_of_a_fifo_or_device_does_not_block(self):
        work = os.path.join(ARGS.work, "stats_special")
        shutil.rmtree(work, ignore_errors=True)
        os.makedirs(work)
        fifo = os.path.join(work, "particles.csv")
        os.mkfifo(fifo)
        for target in (fifo, "/dev/zero"):
            with self.subTest(file=target):
                self.assert_refused(["stats", target], work,
                                    "cannot open particle file '%s': not a regular file" % target,
                                    ["particles.csv"])

    def test_particle_file_over_the_size_cap(self):
        # A sparse file of 64 GiB (no disk space used): more than 256 bytes for each of the 1e8
        # particles allowed, refused from its size before a byte is read; --max-particles
        # lowers the cap with the count.
        for suffix in ("csv", "h5"):
            with self.subTest(format=suffix):
                def sparse(work):
                    with open(os.path.join(work, "huge." + suffix), "wb") as f:
                        f.truncate(64 << 30)
                    return "huge." + suffix
                work, scenario = self.special_file_case("particle_size_" + suffix, sparse)
                keep = os.listdir(work)
                self.assert_refused(["run", scenario], work,
                                    "huge.%s: %d bytes, expected at most 2.56e+10 bytes" %
                                    (suffix, 64 << 30), keep)
        def rows(work):  # 1,800 good rows (about 72 kB): above the cap of 10 particles
            with open(os.path.join(work, "rows.csv"), "w", encoding="utf-8") as f:
                for i in range(1800):
                    f.write("%.9f,%.9f,%.9f,0.001\n" % (0.002 * i, 0.0, 0.0))
            return "rows.csv"
        work, scenario = self.special_file_case("particle_size_lowered", rows)
        keep = os.listdir(work)
        self.assert_refused(["run", scenario, "--max-particles", "10"], work,
                            "expected at most 6.81e+04 bytes (256 bytes per particle for at most "
                            "10 particles)", keep)

    def test_checkpoint_fifo_or_device_does_not_block(self):
        work = os.path.join(ARGS.work, "checkpoint_special")
        shutil.rmtree(work, ignore_errors=True)
        os.makedirs(work)
        fifo = os.path.join(work, "checkpoint.h5")
        os.mkfifo(fifo)
        for target in (fifo, "/dev/zero"):
            with self.subTest(checkpoint=target):
                self.assert_refused(["run", "--restart", target], work,
                                    "checkpoint '%s' does not exist or is not a regular file" %
                                    target, ["checkpoint.h5"])

    def test_header_is_required(self):
        # The runner itself rejects a case without its expectation (so no case passes blindly).
        bad = os.path.join(ARGS.work, "no_header.yaml")
        os.makedirs(ARGS.work, exist_ok=True)
        with open(bad, "w") as f:
            f.write("specimen: {}\n")
        with self.assertRaises(ValueError):
            read_case(bad)


if __name__ == "__main__":
    cli_common.main(sys.modules[__name__])
