"""Helpers shared by the ddem scripts (strong_scaling.py, stability_map.py, compare_schemes.py):
one-message errors, finding programs, core counts and cleaning Open MPI's launcher output."""
import os
import re
import shutil


class Failure(Exception):
    """An error to report as one message, without a traceback."""


def fail(message):
    raise Failure(message)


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


def make_dir(path):
    """Creates `path` (and parents) if needed; Failure naming it if that is impossible."""
    try:
        os.makedirs(path, exist_ok=True)
    except OSError as e:
        fail(f"cannot create '{path}': {e.strerror}")
    return path


def mpi_env():
    """The environment for mpirun: Open MPI refuses root without its two consent variables."""
    env = dict(os.environ)
    if os.geteuid() == 0:
        env["OMPI_ALLOW_RUN_AS_ROOT"] = "1"
        env["OMPI_ALLOW_RUN_AS_ROOT_CONFIRM"] = "1"
    return env
