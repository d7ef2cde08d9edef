#!/usr/bin/env bash
# Side by side, one after the other on the same block: `syncal adjust` (the product's real
# path: read, solve, σ's, reliability, outputs) and COLMAP's bundle adjuster from pycolmap
# (PyPI wheel: COLMAP + Ceres SPARSE_SCHUR with the wheel's own BLAS) on the same project.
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
  "$work/syncal" adjust "$block/project.toml" -o "$work/out" --timings --quiet
du -sh "$work/out"/* | sed 's/^/  output /'
echo "== pycolmap bundle adjustment"
/usr/bin/time -f "pycolmap: whole Python process %e s wall, peak RSS %M kB" \
  python3 tools/colmap_compare/colmap_ba.py "$block/project.toml" "$threads"
rm -rf "$work"
