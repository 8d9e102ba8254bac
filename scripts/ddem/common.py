"""What every ddem script shares: one-message errors, messages on stdout and stderr, numbers as
text, CSV output and the `main_guard` that turns all of it into exit statuses."""
import csv
import os
import sys
import threading

PROG = os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else "ddem"

# One lock for every message, so that lines of scripts running work in threads stay whole.
_print_lock = threading.Lock()


class Failure(Exception):
    """An error to report as one message, without a traceback (exit status 2)."""


class MissingOutput(Failure):
    """A file that a run did not write (yet)."""


def fail(message):
    """Raises Failure(message)."""
    raise Failure(message)


def note(message):
    """Prints 'PROG: message' on stderr (warnings, progress)."""
    with _print_lock:
        print(f"{PROG}: {message}", file=sys.stderr, flush=True)


def say(message, log=None):
    """Prints `message` on stdout; also appends it to the list `log` if given."""
    with _print_lock:
        print(message, flush=True)
        if log is not None:
            log.append(message)


def fmt(value, digits=None):
    """A number as text for a `--set` override or a CSV cell: a float as the shortest text that
    reads back as the same double (or with `digits` significant digits); anything else by str."""
    if not isinstance(value, float):
        return str(value)
    return repr(value) if digits is None else f"{value:.{digits}g}"


def parse_ranks(text, example="1,2,4,8"):
    """A --ranks value: a comma-separated list of distinct positive integers, sorted."""
    try:
        ranks = [int(t) for t in text.split(",") if t.strip()]
    except ValueError:
        fail(f"--ranks: '{text}' is not a comma-separated list of integers")
    if not ranks or any(n < 1 for n in ranks):
        fail(f"--ranks: '{text}': give positive integers, e.g. {example}")
    if len(set(ranks)) != len(ranks):
        fail(f"--ranks: '{text}' repeats a rank count")
    return sorted(ranks)


def make_dir(path):
    """Creates `path` (and parents) if needed and returns it; Failure naming it if impossible."""
    try:
        os.makedirs(path, exist_ok=True)
    except OSError as e:
        fail(f"cannot create '{path}': {e.strerror}")
    return path


def write_csv(path, header, rows):
    """Writes a CSV file: the header, then `rows` (sequences of cells, already formatted)."""
    try:
        with open(path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(header)
            w.writerows(rows)
    except OSError as e:
        fail(f"cannot write '{path}': {e.strerror}")


def main_guard(main):
    """Runs `main()` and exits with its status: its return value (None: 0); 2 with one message
    'PROG: error: ...' for a Failure; 130 for Ctrl-C; 1 when stdout was closed early (a pipe
    into `head`). argparse's own exits (2 for usage errors) pass through."""
    try:
        code = main()
    except Failure as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        code = 2
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        code = 130
    except BrokenPipeError:
        # Python would complain again when it flushes stdout at exit.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        code = 1
    sys.exit(code or 0)
