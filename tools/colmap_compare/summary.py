#!/usr/bin/env python3
"""Steady iterations of `syncal adjust --timings` runs against Ceres' mean iteration.

Usage: summary.py SYNCAL_BEFORE COLMAP_OUTPUT SYNCAL_AFTER (the captured outputs of run.sh).

syncal's steady iteration: the mean of (assembly + factorisation + solve) over iterations
2 to the last, plus the mean evaluation over iterations 2 to the last but one (the last
evaluates residuals only, with no Jacobians). Iteration 1 is left out: it pays for fresh
buffers. Ceres' mean iteration is its minimizer time over its iterations, as colmap_ba.py
prints it (the unsuccessful ones, which skip the Jacobians, included).
"""
import re
import sys

ITER = re.compile(
    r"iteration +(\d+): assembly \+ Schur ([0-9.]+), factorisation \+ solve ([0-9.]+), "
    r"evaluation ([0-9.]+)"
)


def steady(path):
    rows = [tuple(float(x) for x in m.groups()) for m in ITER.finditer(open(path).read())]
    later = [r for r in rows if r[0] >= 2]
    if not later:
        return None
    solve = sum(r[1] + r[2] for r in later) / len(later)
    with_jac = later[:-1] or later
    return solve + sum(r[3] for r in with_jac) / len(with_jac)


def main():
    before, colmap, after = sys.argv[1:4]
    m = re.search(r"mean iteration ([0-9.]+) s", open(colmap).read())
    ceres = float(m.group(1)) if m else None
    print("== steady iteration, s (ratio to Ceres' mean iteration)")
    runs = [("syncal before Ceres", steady(before)), ("syncal after Ceres", steady(after))]
    for name, s in runs:
        if s is None:
            print(f"  {name}: no iteration 2 in its timings")
        elif ceres:
            print(f"  {name}: {s:.3f} ({s / ceres:.3f} x)")
        else:
            print(f"  {name}: {s:.3f}")
    print(f"  Ceres mean iteration: {ceres if ceres is not None else 'not found'}")


if __name__ == "__main__":
    main()
