#!/usr/bin/env bash
# Side-by-side: syncal's engine and Ceres' SPARSE_SCHUR on the same exported problem.
# Needs Debian's libceres-dev (installed here if missing). Run by hand; not part of CI.
# Usage: tools/ceres_compare/run.sh CAMERAS [ITERATIONS]
set -euo pipefail
cd "$(dirname "$0")/../.."
cams=${1:-1000}
iters=${2:-3}
if ! [ -d /usr/include/ceres ]; then apt-get install -y libceres-dev; fi
work=$(mktemp -d)
g++ -O3 -std=c++17 -I/usr/include/eigen3 tools/ceres_compare/ba_compare.cc -o "$work/ba_compare" -lceres -lglog -lgflags -lpthread
cargo build --release --example bench_lsq
./target/release/examples/bench_lsq "$cams" "$iters" --no-stats --export "$work/problem.txt"
"$work/ba_compare" "$work/problem.txt" "$iters"
rm -rf "$work"
