"""Launching ddem from a script: finding programs, core counts, the mpirun command line and
environment (Open MPI as root, oversubscription), and reading errors out of a run's output."""
import os
import re
import shlex
import shutil
import subprocess
import time

from .common import fail, note


def find_program(name, what, option):
    """Absolute path of `name` (a path, or a command on PATH); Failure naming `option` if not."""
    if os.sep in name:
        if not os.path.isfile(name):
            fail(f"{what} '{name}' does not exist (set it with {option})")
        if not os.access(name, os.X_OK):
            fail(f"{what} '{name}' is not executable")
        return os.path.abspath(name)
    path = shutil.which(name)
    if path is None:
        fail(f"{what} '{name}' is not on PATH (set it with {option})")
    return path


def rank_counts(text, option):
    """The rank counts of a comma-separated option such as --ranks 1,2,4 (each >= 1); a clear
    error naming the option otherwise."""
    try:
        counts = [int(r) for r in text.split(",")]
    except ValueError:
        fail(f"{option}: expected comma-separated integers >= 1, got '{text}'")
    if not counts or min(counts) < 1:
        fail(f"{option}: expected comma-separated integers >= 1, got '{text}'")
    return counts


def physical_cores():
    """Physical cores this process may use (Open MPI's slot count without --use-hwthread-cpus)."""
    try:
        cpus = sorted(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1
    cores = set()
    for c in cpus:
        base = f"/sys/devices/system/cpu/cpu{c}/topology"
        try:
            with open(f"{base}/physical_package_id") as f:
                pkg = f.read().strip()
            with open(f"{base}/core_id") as f:
                core = f.read().strip()
        except OSError:
            return len(cpus)
        cores.add((pkg, core))
    return max(1, len(cores))


def mpi_env():
    """The environment for mpirun: Open MPI refuses root without its two consent variables."""
    env = dict(os.environ)
    if os.geteuid() == 0:
        env["OMPI_ALLOW_RUN_AS_ROOT"] = "1"
        env["OMPI_ALLOW_RUN_AS_ROOT_CONFIRM"] = "1"
    return env


def mpirun_prefix(mpirun, ranks, bind="none", oversubscribe=False, extra=()):
    """`mpirun -n RANKS --bind-to BIND [--oversubscribe] EXTRA...`. Several mpiruns at once need
    bind "none", or they all pin their ranks to the first cores."""
    cmd = [mpirun, "-n", str(ranks), "--bind-to", bind]
    if oversubscribe:
        cmd.append("--oversubscribe")
    return cmd + list(extra)


def run_command(cmd, env=None, timeout=None):
    """Runs `cmd` with text stdout and stderr captured: (CompletedProcess, wall seconds)."""
    t0 = time.monotonic()
    try:
        proc = subprocess.run(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True, timeout=timeout)
    except OSError as e:
        fail(f"cannot start '{cmd[0]}': {e.strerror}")
    return proc, time.monotonic() - t0


def output_tail(text, lines=40):
    """The last `lines` lines of a program's output, indented, for an error message."""
    parts = launcher_lines(text)
    if len(parts) > lines:
        parts = [f"[... {len(parts) - lines} lines cut ...]"] + parts[-lines:]
    return "\n".join("    " + p for p in parts)


def run_checked(cmd, env, what, verbose=False):
    """run_command, failing with the exit status, the command and the tails of stderr and
    stdout when `cmd` does not exit 0. Returns (CompletedProcess, wall seconds)."""
    if verbose:
        note("  " + shlex.join(cmd))
    proc, wall = run_command(cmd, env)
    if proc.returncode != 0:
        why = {2: " (usage or input error)", 3: " (the run went unstable)"}.get(
            proc.returncode, "")
        msg = [f"{what} failed with exit status {proc.returncode}{why}:", "  " + shlex.join(cmd)]
        if proc.stderr.strip():
            msg += ["  stderr:", output_tail(proc.stderr)]
        if proc.stdout.strip():
            msg += ["  stdout:", output_tail(proc.stdout, 15)]
        fail("\n".join(msg))
    return proc, wall


class Launcher:
    """Runs `ddem ARGS`, under `mpirun -n RANKS --bind-to none` unless `mpirun` is None, with
    mpi_env(). `oversubscribe` None: when RANKS exceeds the physical cores."""

    def __init__(self, ddem, mpirun=None, ranks=1, oversubscribe=None):
        self.ddem, self.mpirun, self.ranks = ddem, mpirun, ranks
        self.oversubscribe = ranks > physical_cores() if oversubscribe is None else oversubscribe
        self.env = mpi_env()

    def command(self, ddem_args, ranks=None, parallel=True):
        """The command line; `ranks` overrides the rank count, parallel=False drops mpirun."""
        prefix = []
        if parallel and self.mpirun is not None:
            prefix = mpirun_prefix(self.mpirun, self.ranks if ranks is None else ranks,
                                   oversubscribe=self.oversubscribe)
        return prefix + [self.ddem] + list(ddem_args)

    def run(self, ddem_args, ranks=None, parallel=True, timeout=None):
        """(CompletedProcess, wall seconds, command line)."""
        cmd = self.command(ddem_args, ranks, parallel)
        proc, wall = run_command(cmd, self.env, timeout)
        return proc, wall, cmd


def launcher_lines(text):
    """The non-blank lines of a run's output without Open MPI's dashed "a process returned a
    non-zero exit code" boxes, which only repeat the exit status; every other box (no slots,
    run as root, ...) is kept with its frame."""
    out, box, in_box = [], [], False
    for line in text.splitlines():
        if re.fullmatch(r"-{20,}", line.strip()):
            if in_box:
                body = "\n".join(box)
                if not ("Primary job" in body or "exited with non-zero status" in body
                        or "non-zero exit code" in body):
                    out += [line] + box + [line]
                box, in_box = [], False
            else:
                in_box = True
            continue
        (box if in_box else out).append(line)
    out += box
    return [l.rstrip() for l in out if l.strip()]


def first_error(text):
    """The first line of a run's output that mentions an error, without the "ddem: error: "
    prefix (or its last line, or "(no message)")."""
    lines = launcher_lines(text)
    for l in lines:
        if "error" in l:
            return re.sub(r"^ddem: error: ", "", l.strip())
    return lines[-1].strip() if lines else "(no message)"


def time_step_of(stdout):
    """The time step (s) that `ddem run` prints ("dt ... s (critical estimate ..."), or None."""
    m = re.search(r"dt (\S+) s \(critical estimate", stdout)
    return float(m.group(1)) if m else None
