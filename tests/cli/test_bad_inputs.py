#!/usr/bin/python3
"""Bad-input corpus: every file in tests/cli/bad_inputs/*.yaml is one case. Its first line is
`# expect: <fragment>`; an optional second line `# args: <ddem arguments>` replaces the default
`run {case}` ({case} is the file, {dir} the corpus folder, also in the fragment). Each case runs at 2 MPI ranks and
must exit with status 2 and exactly one `ddem: error:` line on stderr, containing the fragment.

usage: test_bad_inputs.py --ddem PATH --mpiexec PATH --source DIR --work DIR
"""
import glob
import os
import shlex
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


def run_ddem(argv, cwd):
    env = cli_common.mpirun_env()
    cmd = [ARGS.mpiexec, "-n", str(RANKS), "--oversubscribe", ARGS.ddem] + argv
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=cwd, timeout=300)
    return p.returncode, p.stderr


class BadInputs(unittest.TestCase):
    def cases(self):
        return sorted(glob.glob(os.path.join(corpus_dir(), "*.yaml")))

    def test_corpus_is_complete(self):
        names = {os.path.splitext(os.path.basename(p))[0] for p in self.cases()}
        self.assertEqual(sorted(set(REQUIRED) - names), [], "cases missing from the corpus")

    def test_each_case_fails_with_its_message(self):
        cases = self.cases()
        self.assertGreaterEqual(len(cases), len(REQUIRED))
        for path in cases:
            name = os.path.splitext(os.path.basename(path))[0]
            with self.subTest(case=name):
                fragment, argv = read_case(path)
                # Its own working directory, so a run that got too far leaves nothing behind.
                work = os.path.join(ARGS.work, name)
                os.makedirs(work, exist_ok=True)
                code, err = run_ddem(argv, work)
                errors = [line for line in err.splitlines() if line.startswith("ddem: error:")]
                self.assertEqual(code, 2, msg=err)
                self.assertEqual(len(errors), 1, msg=err)
                self.assertIn(fragment, errors[0])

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
