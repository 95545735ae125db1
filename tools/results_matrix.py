#!/usr/bin/env python3
"""Solves the fixed matrix of tasks that a refactoring must not change and prints
iterations and objectives to the last bit.

    tools/results_matrix.py [--motus BINARY] [--out FILE] [--against FILE]

The matrix: the arm's cases 1, 2 and 3r with differential inclusion and direct
collocation, each discretization (cd, hermite, bspline, chebyshev), N = 50 and 200,
and the four upper-body tasks with their files' settings. Each line is
`name status iterations objective final_time`, the floats as exact hexadecimal
(float.hex) and as 17 significant digits. With --against, lines that differ from the
earlier output are listed and the exit code is 1; objectives that differ are also
compared relatively.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def cases():
    for case in ["case1", "case2", "case3r"]:
        for f in ["di", "dc"]:
            for d in ["cd", "hermite", "bspline", "chebyshev"]:
                for n in [50, 200]:
                    args = ["--formulation", f, "--discretization", d, "--intervals", str(n)]
                    yield f"{case}-{f}-{d}-{n}", f"examples/arm/{case}.toml", args
    for task in ["reach", "reach-min-time", "lift-and-place", "reach-around-obstacle"]:
        yield task, f"examples/upper-body/{task}.toml", []


def run(motus, name, task, args, work):
    out = os.path.join(work, name)
    cmd = [motus, "solve", os.path.join(ROOT, task), "--quiet", "--output", out] + args
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    path = os.path.join(out, "result.json")
    if not os.path.exists(path):
        return f"{name} error(exit {proc.returncode}) - - -"
    with open(path) as fh:
        r = json.load(fh)
    obj, t = float(r["objective"]), float(r["final_time"])
    return f"{name} {r['status']} {r['iterations']} {obj.hex()} {t.hex()} ({obj:.17g})"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--motus", default=os.path.join(ROOT, "target/release/motus"))
    ap.add_argument("--out", help="write the lines to this file too")
    ap.add_argument("--against", help="an earlier output to compare with")
    a = ap.parse_args()
    lines = []
    with tempfile.TemporaryDirectory() as work:
        for name, task, args in cases():
            line = run(a.motus, name, task, args, work)
            print(line, flush=True)
            lines.append(line)
    if a.out:
        with open(a.out, "w") as fh:
            fh.write("\n".join(lines) + "\n")
    if a.against:
        with open(a.against) as fh:
            before = {l.split()[0]: l for l in fh.read().splitlines() if l.strip()}
        differ = 0
        for line in lines:
            name = line.split()[0]
            old = before.get(name)
            if old != line:
                differ += 1
                print(f"DIFFERS {name}\n  before {old}\n  after  {line}")
                try:
                    x, y = float.fromhex(old.split()[3]), float.fromhex(line.split()[3])
                    print(f"  objective relative difference {abs(x - y) / max(abs(x), 1e-300):.3e}")
                except (AttributeError, IndexError, ValueError):
                    pass
        print(f"{len(lines) - differ} of {len(lines)} identical")
        sys.exit(1 if differ else 0)


if __name__ == "__main__":
    main()
