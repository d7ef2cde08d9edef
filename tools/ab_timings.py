#!/usr/bin/env python3
"""A/B timings of `syncal adjust` binaries, run alternately on one project.

By hand only (never run by CI or the README's two commands). On a shared 2-core VM the
speed of the same binary drifts by tens of per cent from minute to minute, so two builds
are only told apart by running them in turn, many times, and comparing pair by pair:

    cp target/release/syncal /tmp/syncal_a   # before the change
    cargo build --release && cp target/release/syncal /tmp/syncal_b
    python3 tools/ab_timings.py --runs 4 /tmp/big/project.toml /tmp/syncal_a /tmp/syncal_b

Each run is `BINARY adjust PROJECT -o TMP --timings --quiet` under `/usr/bin/time`; its
output folder is removed afterwards. Per run it prints, from the `--timings` report on
stderr: the steady iteration (mean of iterations 2 on of assembly + factorisation + solve,
plus the mean evaluation of iterations 2 on but the last, which since 9ff9754 evaluates
only residuals when it ends a Gauss-Newton solve) and its factorisation + solve, covariance, reliability and its
selected inverse, σ's + summary, (covariance + reliability) / steady iteration (the
issue-14 ratio), and from `time` the wall and system seconds and peak RSS. At the end,
the median of each figure per binary.
"""

import argparse
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile

ITERATION = re.compile(
    r"iteration +(\d+): assembly \+ Schur ([\d.]+), factorisation \+ solve ([\d.]+), "
    r"evaluation ([\d.]+)"
)
PHASES = re.compile(
    r"covariance ([\d.]+), reliability ([\d.]+) \(selected inverse ([\d.]+)\), "
    r"σ's \+ summary ([\d.]+)"
)
TIME = re.compile(r"AB_WALL (\S+) AB_SYS (\S+) AB_RSS (\d+)")


def one_run(binary, project):
    """The figures of one run, or an error message."""
    out = tempfile.mkdtemp(prefix="ab_timings_")
    try:
        cmd = ["/usr/bin/time", "-f", "AB_WALL %e AB_SYS %S AB_RSS %M", binary, "adjust",
               project, "-o", out, "--timings", "--quiet"]
        p = subprocess.run(cmd, capture_output=True, text=True)
    finally:
        shutil.rmtree(out, ignore_errors=True)
    err = p.stderr
    its = [(float(a), float(f), float(e)) for _, a, f, e in ITERATION.findall(err)]
    phases, time = PHASES.search(err), TIME.search(err)
    if p.returncode != 0 or not its or not phases or not time:
        return None, f"{binary}: exit {p.returncode}; stderr:\n{err}"
    steady = its[1:] or its
    # The last iteration of a Gauss-Newton solve evaluates only the residuals of its trial
    # (its step is below the tolerance, and its factor serves the covariance): the
    # evaluation is averaged over the iterations before it, where there are any.
    full = steady[:-1] or steady
    cov, rel, sel, sig = map(float, phases.groups())
    it_s = (statistics.mean(i[0] + i[1] for i in steady)
            + statistics.mean(i[2] for i in full))
    return {
        "steady_s": it_s,
        "factor_s": statistics.mean(i[1] for i in steady),
        "covariance_s": cov,
        "reliability_s": rel,
        "selected_inverse_s": sel,
        "sigmas_s": sig,
        "ratio": (cov + rel) / it_s,
        "wall_s": float(time.group(1)),
        "sys_s": float(time.group(2)),
        "peak_kb": float(time.group(3)),
    }, None


def line(name, fig):
    return name + " " + " ".join(
        f"{k} {v:.0f}" if k == "peak_kb" else f"{k} {v:.3f}" for k, v in fig.items()
    )


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3, help="rounds (each binary once per round)")
    ap.add_argument("project", help="project.toml of the block")
    ap.add_argument("binaries", nargs="+", help="syncal binaries, run in turn")
    args = ap.parse_args()
    names = [os.path.basename(b) for b in args.binaries]
    if len(set(names)) != len(names):
        names = args.binaries
    seen = {n: [] for n in names}
    for r in range(args.runs):
        for name, binary in zip(names, args.binaries):
            fig, err = one_run(binary, args.project)
            if err:
                print(err, file=sys.stderr)
                return 2
            seen[name].append(fig)
            print(f"round {r + 1}: " + line(name, fig), flush=True)
    print("medians:")
    for name, figs in seen.items():
        print("  " + line(name, {k: statistics.median(f[k] for f in figs) for k in figs[0]}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
