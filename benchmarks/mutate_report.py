"""Flip each comparison operator of practicecli/thesis/report.py in turn and run its tests.

    python benchmarks/mutate_report.py [--tests tests/test_report.py]

A verdict rule that no test pins can be flipped without a failure: this prints, for
every comparison (<, <=, >, >=, ==, !=) in the module, whether the mutant was caught,
and how many mutants survived. The module is restored afterwards, even on Ctrl-C.
"""

from __future__ import annotations

import argparse
import ast
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MODULE = ROOT / "practicecli" / "report.py"
FLIP = {ast.Lt: ">=", ast.LtE: ">", ast.Gt: "<=", ast.GtE: "<", ast.Eq: "!=", ast.NotEq: "=="}
SYMBOL = {ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">=", ast.Eq: "==", ast.NotEq: "!="}


def mutants(source: str) -> list[tuple[int, int, str, str]]:
    """(line, column of the operator, old, new) for every comparison operator."""
    out = []
    lines = source.splitlines(keepends=True)
    for node in ast.walk(ast.parse(source)):
        if not isinstance(node, ast.Compare):
            continue
        left = node.left
        for op, right in zip(node.ops, node.comparators, strict=True):
            if type(op) in FLIP:
                # the operator lies between the end of the left operand and the right one
                line = left.end_lineno or node.lineno
                text = lines[line - 1]
                sym = SYMBOL[type(op)]
                col = text.find(sym, left.end_col_offset or 0)
                if col >= 0:
                    out.append((line, col, sym, FLIP[type(op)]))
            left = right
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tests", default="tests/test_report.py")
    ap.add_argument("--out", default=None, help="Also write the JSON here.")
    args = ap.parse_args()
    original = MODULE.read_text()
    results = []
    try:
        for line, col, old, new in mutants(original):
            lines = original.splitlines(keepends=True)
            text = lines[line - 1]
            lines[line - 1] = text[:col] + new + text[col + len(old) :]
            MODULE.write_text("".join(lines))
            r = subprocess.run(
                [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", args.tests],
                cwd=ROOT,
                capture_output=True,
                text=True,
            )
            caught = r.returncode != 0
            results.append({"line": line, "from": old, "to": new, "caught": caught})
            print(f"line {line}: {old} -> {new}: {'caught' if caught else 'SURVIVED'}", flush=True)
    finally:
        MODULE.write_text(original)
    survived = [m for m in results if not m["caught"]]
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                            capture_output=True, text=True).stdout.strip()  # fmt: skip
    summary = {"mutants": len(results), "caught": len(results) - len(survived),
               "survived": survived, "commit": commit, "tests": args.tests}  # fmt: skip
    print(json.dumps(summary))
    if args.out:
        Path(args.out).write_text(json.dumps(summary, indent=1) + "\n")


if __name__ == "__main__":
    main()
