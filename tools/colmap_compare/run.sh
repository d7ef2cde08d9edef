#!/usr/bin/env bash
# Side by side on the same block: `syncal adjust` (the product's real path: read, solve,
# σ's, reliability, outputs), COLMAP's bundle adjuster from pycolmap (PyPI wheel: COLMAP +
# Ceres SPARSE_SCHUR with the wheel's own BLAS) on the same project, then `syncal adjust`
# once more, and the steady iterations of both syncal runs against Ceres' mean iteration.
# By hand; not part of CI. Needs `pip install pycolmap` (PYTHONPATH is passed through).
# Usage: tools/colmap_compare/run.sh [BLOCK_DIR] [THREADS]
#   BLOCK_DIR defaults to a fresh `syncal simulate --preset large` (10,000 images).
set -euo pipefail
cd "$(dirname "$0")/../.."
threads=${2:-2}
cargo build --release --quiet
work=$(mktemp -d)
cp target/release/syncal "$work/syncal"
block=${1:-$work/block}
if ! [ -f "$block/project.toml" ]; then
  echo "simulating the large preset into $block"
  "$work/syncal" simulate --preset large -o "$block" --quiet
fi
echo "== syncal adjust ($(git rev-parse --short HEAD))"
/usr/bin/time -f "syncal: whole run %e s wall, %U s user, %S s system, peak RSS %M kB" \
  "$work/syncal" adjust "$block/project.toml" -o "$work/out" --timings --quiet 2>&1 |
  tee "$work/before.txt"
du -sh "$work/out"/* | sed 's/^/  output /'
echo "== pycolmap bundle adjustment"
/usr/bin/time -f "pycolmap: whole Python process %e s wall, peak RSS %M kB" \
  python3 tools/colmap_compare/colmap_ba.py "$block/project.toml" "$threads" 2>&1 |
  tee "$work/colmap.txt"
echo "== syncal adjust again (the machine's speed drifts: one run on each side of Ceres')"
/usr/bin/time -f "syncal: whole run %e s wall, peak RSS %M kB" \
  "$work/syncal" adjust "$block/project.toml" -o "$work/out2" --timings --quiet 2>&1 |
  tee "$work/after.txt"
python3 tools/colmap_compare/summary.py "$work/before.txt" "$work/colmap.txt" "$work/after.txt"
rm -rf "$work"
