#!/usr/bin/env python3
"""No function in src/ or apps/ is longer than the limit (default 80 lines, body included).

A definition is a line at column 0 (namespace scope) that opens a brace and is not a type,
namespace or initializer; its length runs to the matching closing brace at column 0.
Exit 0 if every function fits, 1 with the offenders listed otherwise.
"""
import argparse
import pathlib
import re
import sys

NOT_FUNCTION = re.compile(r"^(namespace|struct|class|enum|union|extern|template\s*<[^>]*>\s*(struct|class))\b")


def functions(path):
    """(name line, first line number, length in lines) of each namespace-scope definition."""
    lines = path.read_text().splitlines()
    out, k = [], 0
    while k < len(lines):
        line = lines[k]
        start = k
        if line and not line[0].isspace() and not line.startswith(("#", "//", "}")) \
                and not NOT_FUNCTION.match(line) and "(" in line:
            # The signature may span lines until the opening brace.
            j = k
            while j < len(lines) and "{" not in lines[j] and not lines[j].rstrip().endswith(";"):
                j += 1
            if j < len(lines) and "{" in lines[j] and not lines[j].rstrip().endswith(";") \
                    and not re.search(r"=\s*\{", lines[j]):
                depth, end = 0, j
                for end in range(j, len(lines)):
                    depth += lines[end].count("{") - lines[end].count("}")
                    if depth <= 0:
                        break
                out.append((line.strip(), start + 1, end - start + 1))
                k = end + 1
                continue
        k += 1
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--source", required=True, help="repository root")
    ap.add_argument("--limit", type=int, default=80)
    args = ap.parse_args()
    root = pathlib.Path(args.source)
    long, count = [], 0
    for folder in ("src", "apps"):
        for path in sorted((root / folder).rglob("*.cpp")):
            for name, line, length in functions(path):
                count += 1
                if length > args.limit:
                    long.append(f"{path.relative_to(root)}:{line}: {length} lines: {name}")
    for entry in long:
        print("test_function_length:", entry)
    if count < 100:
        long.append(f"only {count} functions found: wrong --source?")
        print("test_function_length:", long[-1])
    print(f"test_function_length: {count} functions, limit {args.limit} lines: "
          f"{'OK' if not long else f'{len(long)} too long'}")
    return 1 if long else 0


if __name__ == "__main__":
    sys.exit(main())
