#!/usr/bin/python3
"""Bad-input corpus: every file in tests/cli/bad_inputs/*.yaml is one case. Its first line is
`# expect: <fragment>`; an optional second line `# args: <ddem arguments>` replaces the default
`run {case}` ({case} is the file, {dir} the corpus folder, also in the fragment). Each case runs at
2 MPI ranks and must exit with status 2 and exactly one `ddem: error:` line on stderr, containing
the fragment, and write nothing: its working directory (where the default output.directory
lies) stays empty and the corpus folder unchanged. Also: a scenario that is a FIFO, and a lattice
of 10^9 particles under `ulimit -v` (refused before anything is allocated).

usage: test_bad_inputs.py --ddem PATH --mpiexec PATH --source DIR --work DIR
"""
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
RANKS = 2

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
        for path in cases:
            name = os.path.splitext(os.path.basename(path))[0]
            with self.subTest(case=name):
                fragment, argv = read_case(path)
                # Its own, empty working directory: a refused run writes nothing there.
                work = os.path.join(ARGS.work, name)
                shutil.rmtree(work, ignore_errors=True)
                os.makedirs(work)
                code, err = run_ddem(argv, work)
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
