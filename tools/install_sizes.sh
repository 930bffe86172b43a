#!/usr/bin/env bash
# Install sizes: bemap's core and each extra in fresh virtual environments: the venv's size
# minus an empty venv's, and the native libraries in the venv's lib/ (MKL and its runtime:
# intel-openmp, TBB, which the pypardiso wheel brings).
# Usage: tools/install_sizes.sh [WORKDIR]   (run from the repository root; needs the registries)
set -euo pipefail
root=$(pwd)
work=${1:-$(mktemp -d)}
mkdir -p "$work"
python3 -m venv "$work/empty"
base=$(du -sm "$work/empty" | cut -f1)
echo "| install | size | of it MKL and its runtime |"
echo "|---|---:|---:|"
for spec in "." ".[morph]" ".[fuse]" ".[broadcast]" ".[batch]" ".[all]"; do
  env="$work/venv"
  rm -rf "$env"
  python3 -m venv "$env"
  "$env/bin/pip" install -q "$root/$spec" >/dev/null 2>&1
  size=$(( $(du -sm "$env" | cut -f1) - base ))
  mkl=$(du -smc "$env"/lib/*.so* 2>/dev/null | tail -1 | cut -f1)
  echo "| \`bemap${spec#.}\` | ${size} MiB | ${mkl:-0} MiB |"
done
rm -rf "$work/venv" "$work/empty"
