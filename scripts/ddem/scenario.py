"""Readers of a run's text files: the scenario (scenario.resolved.yaml, or any scenario file)
and the end-of-run summary.txt."""
import re

from .common import MissingOutput, fail


def _loader():
    try:
        import yaml
    except ImportError:
        fail("python3-yaml is needed to read scenarios (apt-get install python3-yaml)")

    class ScenarioLoader(yaml.SafeLoader):
        """YAML 1.1 without its gap: ddem writes numbers such as 1e+08, which plain PyYAML
        reads as strings (it wants a dot in the mantissa)."""

    ScenarioLoader.add_implicit_resolver(
        "tag:yaml.org,2002:float",
        re.compile(r"^[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)[eE][-+]?[0-9]+$"),
        list("-+0123456789."))
    return yaml, ScenarioLoader


def read_scenario(path):
    """A scenario file as nested dicts and lists (numbers as int or float)."""
    yaml, loader = _loader()
    try:
        with open(path) as f:
            doc = yaml.load(f, Loader=loader)
    except FileNotFoundError:
        raise MissingOutput(f"'{path}' does not exist") from None
    except OSError as e:
        fail(f"cannot read '{path}': {e.strerror}")
    except yaml.YAMLError as e:
        fail(f"'{path}' is not valid YAML: {e}")
    if not isinstance(doc, dict):
        fail(f"'{path}' is not a scenario")
    return doc


class Summary:
    """summary.txt, written when a run finishes: .text, and what it states as numbers (None when
    a line is missing): final_time (s), final_step, bonds_intact, bonds_broken, contacts,
    wall_seconds, steps, phase_seconds {phase: s, maximum over ranks}, setup_seconds (set-up
    wall s) and peak_rss_mb_min, peak_rss_mb_mean, peak_rss_mb_max (peak RSS per rank, MiB);
    provenance {key: text} of its provenance block (overrides a list, ranks an int; {} without
    one)."""

    def __init__(self, path, text):
        self.path, self.text = path, text

        def find(pattern, convert=float, group=1):
            m = re.search(pattern, text, re.M)
            return convert(m.group(group)) if m else None

        self.final_time = find(r"^final state at t = (\S+) s")
        self.final_step = find(r"^final state at t = \S+ s \(step (\d+)\)", int)
        self.bonds_intact = find(r"bonds intact (\d+), broken (\d+)", int, 1)
        self.bonds_broken = find(r"bonds intact (\d+), broken (\d+)", int, 2)
        self.contacts = find(r"active contacts (\d+)", int)
        self.wall_seconds = find(r"wall time (\S+) s, \d+ steps")
        self.steps = find(r"wall time \S+ s, (\d+) steps", int)
        m = re.search(r"phase times \(max over ranks, s\):(.*)$", text, re.M)
        pairs = re.findall(r"(\w+) (\S+)", m.group(1)) if m else []
        self.phase_seconds = {k: float(v) for k, v in pairs}
        resources = (r"^  set-up (\S+) s; peak RSS per rank: min (\S+) MB, mean (\S+) MB, "
                     r"max (\S+) MB$")
        self.setup_seconds = find(resources, float, 1)
        self.peak_rss_mb_min = find(resources, float, 2)
        self.peak_rss_mb_mean = find(resources, float, 3)
        self.peak_rss_mb_max = find(resources, float, 4)
        self.provenance = _provenance_block(text)


def _provenance_block(text):
    """The `provenance:` block of summary.txt: `  key: value` lines, overrides as
    `    --set ...` lines under `  overrides:`."""
    lines = text.splitlines()
    if "provenance:" not in lines:
        return {}
    out, key = {}, None
    for line in lines[lines.index("provenance:") + 1:]:
        if line.startswith("    --set ") and key == "overrides":
            out[key].append(line[len("    --set "):])
            continue
        m = re.match(r"^  ([a-z0-9_]+):(?: (.*))?$", line)
        if not m:
            break
        key = m.group(1)
        value = m.group(2) or ""
        out[key] = [] if key == "overrides" else int(value) if key == "ranks" else value
    return out


def read_summary(path):
    """summary.txt (see Summary)."""
    try:
        with open(path) as f:
            return Summary(path, f.read())
    except FileNotFoundError:
        raise MissingOutput(f"'{path}' does not exist") from None
    except (OSError, UnicodeDecodeError) as e:
        fail(f"cannot read '{path}': {getattr(e, 'strerror', None) or e}")
