#!/usr/bin/env bash
# Pre-splitting against sbvh and Embree (experiments/configs/presplit.json) on the
# classic architectural scenes of ../shared/scenes, each from a camera inside it, and the
# config's closed mesh; then the summary table. The architectural scenes are read in
# place, never copied in; without them the run has the mesh alone.
# usage: scripts/bench_presplit.sh [BVHLAB] [OUT_DIR]     (about 15 minutes on 2 cores)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bin="${1:-$root/build/release/bvhlab}"
out="${2:-$root/results/presplit}"
scenes_dir="$(cd "$root/.." && pwd)/shared/scenes"
mkdir -p "$out"
/usr/bin/python3 "$root/scripts/with_interiors.py" "$root/experiments/configs/presplit.json" "$scenes_dir" "$out/experiment.json"
"$bin" run "$out/experiment.json" --out "$out"
"$bin" summary "$out/results.json" --markdown
