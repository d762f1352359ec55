#!/usr/bin/env bash
# `make run`: the quick-start experiment on real meshes, its table, JSON and charts.
set -euo pipefail
bin="$1"
out="${BVHLAB_QUICKSTART_OUT:-results/quickstart}"
config="experiments/configs/quickstart.json"
echo "== bvhlab quick start: $config -> $out ($(nproc) cores; under 3 minutes on 2, a progress line on a terminal)"
status=0
"$bin" run "$config" --out "$out" || status=$?
echo
"$bin" plot "$out/results.json" --out "$out" | sed 's/^/chart: /' || status=$?
echo
echo "results: $out/results.json (one JSON per configuration in $out/runs/, the run resumes from them)"
echo "charts:  $out/speed_vs_quality_*.png (and .svg)"
exit $status
