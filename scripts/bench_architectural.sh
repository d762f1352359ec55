#!/usr/bin/env bash
# Every builder against Embree's on the classic architectural scenes of ../shared/scenes
# (Conference, Sibenik, Sponza, Classroom). They are others' work, kept beside the
# project for evaluation only, so they are read in place, never copied in.
# usage: scripts/bench_architectural.sh [BVHLAB] [OUT_DIR]
# env: RUNS (timed builds, default 3); PIPELINES (a JSON list, default every builder);
#      RAYS (a JSON list, default ["diffuse", "random"]); PRIMARY_WIDTH (default 128);
#      EPO (true|false, default false); LAYOUTS (a JSON list, e.g. '["bvh8"]': rays traced
#      on that layout, default the binary tree); EXTRA_SCENES (a JSON list of more scenes,
#      e.g. '["cgal:refined_elephant@subdiv=2"]'); EMBREE_NATIVE (true|false, default false)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bin="${1:-$root/build/release/bvhlab}"
out="${2:-$root/results/architectural}"
scenes_dir="$(cd "$root/.." && pwd)/shared/scenes"
scenes=()
for s in conference sibenik sponza classroom; do
  [ -f "$scenes_dir/$s.obj" ] && scenes+=("\"$scenes_dir/$s.obj\"")
done
if [ ${#scenes[@]} -eq 0 ]; then
  echo "bench_architectural: no scenes in $scenes_dir" >&2
  exit 2
fi
# Every registered builder, and lbvh and binned_sah with the passes that pay most there.
default_pipelines=$("$bin" builders --json | /usr/bin/python3 -c '
import json, sys
names = [s["name"] for s in json.load(sys.stdin)["stages"] if s["kind"] == "builder"]
print(json.dumps(names + ["lbvh+treelet", "binned_sah+treelet"]))')
default_rays='["diffuse", "random"]'
pipelines="${PIPELINES:-$default_pipelines}"
rays="${RAYS:-$default_rays}"
mkdir -p "$out"
list=$(IFS=,; echo "${scenes[*]}")
extra="${EXTRA_SCENES:-[]}"
extra="${extra#[}"; extra="${extra%]}"
[ -n "${extra// /}" ] && list="$list, $extra"
layouts_line=""
[ -n "${LAYOUTS:-}" ] && layouts_line="\"layouts\": $LAYOUTS,"
cat > "$out/experiment.json" <<JSON
{
  "name": "architectural",
  "scenes": [$list],
  "pipelines": $pipelines,
  "threads": [2],
  "rays": $rays,
  "epo": ${EPO:-false},
  $layouts_line
  "embree_native": ${EMBREE_NATIVE:-false},
  "primary_width": ${PRIMARY_WIDTH:-128},
  "runs": ${RUNS:-3}
}
JSON
"$bin" run "$out/experiment.json" --out "$out"
"$bin" plot "$out/results.json" --out "$out" >/dev/null
