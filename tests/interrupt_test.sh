#!/usr/bin/env bash
# Ctrl-C during `bvhlab run`: one line saying what finished and how to resume, exit
# 128 + SIGINT, a results.json of the finished configurations; the same command then
# resumes and completes.
set -euo pipefail
bin=$1 dir=$2
fail() { echo "interrupt test: $*" >&2; exit 1; }
rm -rf "$dir"
mkdir -p "$dir"
cat > "$dir/exp.json" <<'JSON'
{"name": "interrupt", "scenes": ["proc:random:n=30000"],
 "pipelines": ["median", "lbvh", "binned_sah", "sweep_sah", "ploc", "sbvh"],
 "threads": [1], "rays": ["primary"], "primary_width": 32, "embree_native": false}
JSON
"$bin" run "$dir/exp.json" --out "$dir/out" --quiet > "$dir/out.txt" 2> "$dir/err.txt" &
pid=$!
for _ in $(seq 1 1200); do
  compgen -G "$dir/out/runs/*.json" > /dev/null && break
  sleep 0.05
done
compgen -G "$dir/out/runs/*.json" > /dev/null || fail "no configuration finished in 60 s"
kill -INT "$pid"
rc=0
wait "$pid" || rc=$?
[ "$rc" = 130 ] || fail "exit code $rc, not 130; stderr: $(cat "$dir/err.txt")"
grep -q "bvhlab run: interrupted after [1-5] of 6 configurations of this run; [1-5] results in .*results.json; the same command resumes where it stopped" "$dir/err.txt" ||
  fail "no resume line: $(cat "$dir/err.txt")"
/usr/bin/python3 - "$dir/out/results.json" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
assert 1 <= len(j["results"]) < 6 and j["complete"] is False, (len(j["results"]), j["complete"])
PY
"$bin" run "$dir/exp.json" --out "$dir/out" --quiet > /dev/null
/usr/bin/python3 - "$dir/out/results.json" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
assert len(j["results"]) == 6 and j["complete"] is True, (len(j["results"]), j["complete"])
PY
echo "interrupt test: ok"
