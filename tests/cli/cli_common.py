"""What the command-line test scripts share: their arguments and the mpirun environment."""
import argparse
import os
import sys
import unittest


def mpirun_env():
    """The environment for mpirun: Open MPI refuses root without these."""
    return dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")


def main(module):
    """Parses --ddem, --mpiexec, --source and --work into module.ARGS, then runs its tests
    (the remaining arguments go to unittest)."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--ddem", required=True)
    ap.add_argument("--mpiexec", required=True)
    ap.add_argument("--source", required=True)
    ap.add_argument("--work", required=True)
    module.ARGS, rest = ap.parse_known_args()
    os.makedirs(module.ARGS.work, exist_ok=True)
    unittest.main(module=module, argv=[sys.argv[0]] + rest, verbosity=2)
