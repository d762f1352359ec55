#!/usr/bin/env bash
# The metric study (experiments/configs/metric_study.json) on the classic architectural
# scenes of ../shared/scenes (Conference, Sibenik, Sponza, Classroom) and the config's
# two closed meshes, each interior traced from a camera inside it; then the study
# (DIR/metrics.json, its table) and its charts. The architectural scenes are others'
# work, kept beside the project for evaluation only, so they are read in place, never
# copied in; without them the study runs on the closed meshes alone.
# usage: scripts/metric_study.sh [BVHLAB] [OUT_DIR]     (about 30 minutes on 2 cores)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bin="${1:-$root/build/release/bvhlab}"
out="${2:-$root/results/metric_study}"
scenes_dir="$(cd "$root/.." && pwd)/shared/scenes"
mkdir -p "$out"
/usr/bin/python3 "$root/scripts/with_interiors.py" "$root/experiments/configs/metric_study.json" "$scenes_dir" "$out/experiment.json"
"$bin" run "$out/experiment.json" --out "$out"
"$bin" correlate "$out"
"$bin" plot "$out/results.json" --out "$out" >/dev/null
