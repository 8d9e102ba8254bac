"""What reproduce_paper.py hands to a section module.

A section module `scripts/reproduce/<name>.py` defines NAME (its --only value), TITLE, ORDER
(sections run in increasing ORDER) and `run(ctx) -> list[Check]`. It does its work in ctx.out,
reuses every finished run after an interruption (ctx.cached, or the resumable sweep scripts given
a stable directory under ctx.out), writes ctx.out/results.json with the numbers docs/validation.md
quotes, and returns its checks. A check states a tolerance and can fail; a section that could not
do its work raises (the driver reports it as failed and goes on with the next section).
"""
import collections
import hashlib
import json
import os
import pathlib
import shlex
import subprocess
import sys
import time

HERE = pathlib.Path(__file__).resolve().parent
SCRIPTS = HERE.parent
sys.path.insert(0, str(SCRIPTS))  # the ddem package (scripts/ddem)

from ddem.runner import mpi_env, mpirun_prefix, physical_cores  # noqa: E402

Check = collections.namedtuple("Check", "name passed detail")


def check_close(name, value, expected, rel_tol, unit=""):
    """A Check that |value/expected - 1| <= rel_tol, with both numbers and the error."""
    err = value / expected - 1 if expected != 0 else float("inf")
    ok = abs(err) <= rel_tol
    return Check(name, ok, f"{value:.6g}{unit} against {expected:.6g}{unit}: error {err:+.3%} "
                           f"(tolerance {rel_tol:.2%})")


def write_json(path, data):
    """Writes JSON atomically (a half-written file is never seen by a resumed run)."""
    path = pathlib.Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w") as f:
        json.dump(data, f, indent=1, sort_keys=True)
        f.write("\n")
    os.replace(tmp, path)


class Context:
    """See reproduce_paper.py and the module docstring."""

    def __init__(self, name, out, repo, ddem, mpiexec, np, jobs, quick, figures, verbose):
        self.name, self.repo, self.ddem, self.mpiexec = name, repo, ddem, mpiexec
        self.np, self.jobs, self.quick, self.verbose = np, jobs, quick, verbose
        self.out = pathlib.Path(out)
        self.out.mkdir(parents=True, exist_ok=True)
        self.figures = pathlib.Path(figures)
        self.figures.mkdir(parents=True, exist_ok=True)
        self.env = mpi_env()

    def log(self, msg):
        print(f"[{self.name}] {msg}", flush=True)

    def ddem_cmd(self, *args, np=None):
        """mpirun -n NP --bind-to none [--oversubscribe] ddem ARGS..."""
        n = self.np if np is None else np
        return mpirun_prefix(self.mpiexec, n, oversubscribe=n > physical_cores()) + \
            [str(self.ddem)] + [str(a) for a in args]

    def run(self, cmd, log_name, check=True):
        """Runs cmd with its output in ctx.out/<log_name>.log; raises on a non-zero exit when
        `check`. Returns the CompletedProcess (stdout is in the log, not captured)."""
        log_path = self.out / f"{log_name}.log"
        if self.verbose:
            self.log(shlex.join(cmd))
        with open(log_path, "w") as log:
            log.write("$ " + shlex.join(cmd) + "\n")
            log.flush()
            t0 = time.monotonic()
            proc = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT, env=self.env,
                                  cwd=self.out)
            log.write(f"# exit {proc.returncode} after {time.monotonic() - t0:.1f} s\n")
        if check and proc.returncode != 0:
            tail = log_path.read_text().splitlines()[-25:]
            raise RuntimeError(f"exit status {proc.returncode} of {shlex.join(cmd)}; the end of "
                               f"{log_path}:\n    " + "\n    ".join(tail))
        return proc

    def script(self, name, *args, check=True):
        """Runs scripts/<name> with /usr/bin/python3 (output in ctx.out/<name>.log)."""
        cmd = ["/usr/bin/python3", str(SCRIPTS / name)] + [str(a) for a in args]
        return self.run(cmd, pathlib.Path(name).stem, check=check)

    def cached(self, key, inputs, fn, binary_sensitive=True):
        """fn()'s JSON-serialisable result, reused from ctx.out/cache/<key>.json when the stored
        inputs equal `inputs`. With `binary_sensitive` the ddem binary's size and modification
        time are part of the inputs (a rebuild redoes the work; leave it off for runs of hours
        whose inputs are fully described by `inputs`)."""
        full = dict(inputs)
        if binary_sensitive:
            st = os.stat(self.ddem)
            full["ddem_binary"] = [st.st_size, int(st.st_mtime)]
        path = self.out / "cache" / f"{key}.json"
        if path.exists():
            try:
                stored = json.loads(path.read_text())
                if stored.get("inputs") == full:
                    return stored["result"]
            except (ValueError, KeyError):
                pass  # a damaged cache entry is recomputed
        result = fn()
        path.parent.mkdir(exist_ok=True)
        write_json(path, {"inputs": full, "result": result})
        return result


def pyplot(ctx, what):
    """matplotlib.pyplot on the Agg backend, or None (logged: no `what`) without matplotlib."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        ctx.log(f"matplotlib missing: no {what}")
        return None
    return plt


def file_hash(path):
    """sha256 of a file's bytes (to key cached results on the scenario text)."""
    return hashlib.sha256(pathlib.Path(path).read_bytes()).hexdigest()[:16]


PACKING_SOURCES = ("packing.cpp", "packing_relaxer.cpp", "packing_relaxer.hpp")


def packing_code_hash(repo):
    """sha256 of the packing generator's sources (src/specimen/packing*): a packing cached
    under an older generator is generated again."""
    h = hashlib.sha256()
    for name in PACKING_SOURCES:
        h.update(pathlib.Path(repo, "src", "specimen", name).read_bytes())
    return h.hexdigest()[:16]
