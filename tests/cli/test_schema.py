#!/usr/bin/python3
"""The JSON Schema of the scenario format (docs/scenario.schema.json, issue 14 item 5):
`ddem schema` regenerates exactly the committed file; every shipped example
(examples/**/*.yaml) and a resolved scenario validate against it; documents with an unknown key,
a wrong type or a value out of range do not. Validates with python3-jsonschema (Debian) when it
is installed, otherwise with the small validator below (the keywords the schema uses).

usage: test_schema.py --ddem PATH --mpiexec PATH --source DIR --work DIR
"""
import copy
import glob
import json
import os
import re
import subprocess
import sys
import unittest

import cli_common

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..",
                                "scripts"))

ARGS = None


def small_validate(schema, doc, path="$"):
    """Errors of `doc` against `schema` for the keywords ddem's schema uses (a subset of JSON
    Schema 2020-12): type, enum, const, properties, additionalProperties, required,
    propertyNames.pattern, min/maxProperties, items, min/maxItems, the four bounds, anyOf."""
    errors = []
    types = {"object": dict, "array": list, "string": str, "boolean": bool}
    t = schema.get("type")
    if t == "number" or t == "integer":
        ok = isinstance(doc, (int, float)) and not isinstance(doc, bool)
        if t == "integer":
            ok = ok and float(doc).is_integer()
        if not ok:
            return [f"{path}: expected {t}, got {doc!r}"]
    elif t is not None and not isinstance(doc, types[t]):
        return [f"{path}: expected {t}, got {doc!r}"]
    if "enum" in schema and doc not in schema["enum"]:
        errors.append(f"{path}: {doc!r} not in {schema['enum']}")
    if "const" in schema and doc != schema["const"]:
        errors.append(f"{path}: expected {schema['const']!r}")
    for key, test in (("minimum", lambda v, b: v >= b), ("maximum", lambda v, b: v <= b),
                      ("exclusiveMinimum", lambda v, b: v > b),
                      ("exclusiveMaximum", lambda v, b: v < b)):
        if key in schema and not test(doc, schema[key]):
            errors.append(f"{path}: {doc!r} fails {key} {schema[key]}")
    if isinstance(doc, dict):
        props = schema.get("properties", {})
        for k, v in doc.items():
            if k in props:
                errors += small_validate(props[k], v, f"{path}.{k}")
            elif schema.get("additionalProperties") is False:
                errors.append(f"{path}: unknown key {k!r}")
            elif isinstance(schema.get("additionalProperties"), dict):
                errors += small_validate(schema["additionalProperties"], v, f"{path}.{k}")
            pattern = schema.get("propertyNames", {}).get("pattern")
            if pattern and not re.search(pattern, k):
                errors.append(f"{path}: key {k!r} does not match {pattern}")
        errors += [f"{path}: missing {k!r}" for k in schema.get("required", []) if k not in doc]
        if len(doc) < schema.get("minProperties", 0) or len(doc) > schema.get("maxProperties",
                                                                              len(doc)):
            errors.append(f"{path}: wrong number of keys")
    if isinstance(doc, list):
        if len(doc) < schema.get("minItems", 0) or len(doc) > schema.get("maxItems", len(doc)):
            errors.append(f"{path}: wrong number of items")
        if "items" in schema:
            for i, item in enumerate(doc):
                errors += small_validate(schema["items"], item, f"{path}[{i}]")
    if "anyOf" in schema and all(small_validate(s, doc, path) for s in schema["anyOf"]):
        errors.append(f"{path}: matches none of anyOf")
    return errors


def validator(schema):
    """A function doc -> list of error messages."""
    try:
        import jsonschema
    except ImportError:
        return lambda doc: small_validate(schema, doc)
    v = jsonschema.Draft202012Validator(schema)
    jsonschema.Draft202012Validator.check_schema(schema)
    return lambda doc: [f"{'.'.join(map(str, e.path))}: {e.message}" for e in v.iter_errors(doc)]


class Schema(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.path = os.path.join(ARGS.source, "docs", "scenario.schema.json")
        with open(cls.path) as f:
            cls.text = f.read()
        cls.schema = json.loads(cls.text)
        cls.validate = staticmethod(validator(cls.schema))

    def load(self, path):
        from ddem.scenario import read_scenario
        return read_scenario(path)

    def test_regenerated_equals_committed(self):
        proc = subprocess.run([ARGS.ddem, "schema"], capture_output=True, text=True, timeout=60,
                              env=cli_common.mpirun_env())
        self.assertEqual(proc.returncode, 0, proc.stderr)
        self.assertEqual(proc.stdout, self.text,
                         "docs/scenario.schema.json is stale: ddem schema > "
                         "docs/scenario.schema.json")

    def test_every_example_validates(self):
        examples = sorted(glob.glob(os.path.join(ARGS.source, "examples", "**", "*.yaml"),
                                    recursive=True))
        self.assertGreaterEqual(len(examples), 5)
        for path in examples:
            with self.subTest(example=os.path.relpath(path, ARGS.source)):
                self.assertEqual(self.validate(self.load(path)), [])

    def test_resolved_scenario_validates(self):
        example = os.path.join(ARGS.source, "examples", "simple_cubic", "rigid.yaml")
        proc = subprocess.run([ARGS.ddem, "check", example], capture_output=True, text=True,
                              timeout=120, env=cli_common.mpirun_env())
        self.assertEqual(proc.returncode, 0, proc.stderr)
        resolved = proc.stdout[:proc.stdout.index("ddem check:")]
        path = os.path.join(ARGS.work, "resolved.yaml")
        with open(path, "w") as f:
            f.write(resolved + 'provenance: {version: "0.1.0", ranks: 2}\n')
        self.assertEqual(self.validate(self.load(path)), [])

    def test_broken_documents_fail(self):
        doc = self.load(os.path.join(ARGS.source, "examples", "simple_cubic", "rigid.yaml"))
        broken = {
            "unknown top-level key": lambda d: d.update(tiem={"end": 1}),
            "unknown nested key": lambda d: d["time"].update(safty=0.5),
            "wrong type": lambda d: d["material"].update(kn="stiff"),
            "out of range": lambda d: d["time"].update(safety=1.5),
            "bad choice": lambda d: d.update(scheme="implicit"),
            "missing required": lambda d: d.pop("material"),
            "two predicates in a set": lambda d: d["sets"]["top"].update(all=True),
        }
        for name, change in broken.items():
            with self.subTest(case=name):
                d = copy.deepcopy(doc)
                change(d)
                self.assertNotEqual(self.validate(d), [], name)


if __name__ == "__main__":
    cli_common.main(sys.modules[__name__])
