#!/usr/bin/env bash
# The end of `make test`: its wall time, each suite's test time and count, and the ten
# slowest tests of both suites, from ctest's own lines ("  Test  #12: NAME ....   Passed   3.21 sec").
# Usage: test_report.sh START_EPOCH_SECONDS PRESET=CTEST_LOG...
set -euo pipefail
start=$1; shift
now=$(date +%s)
elapsed=$((now - start))
printf '== make test: %d min %02d s wall (budget 15 min: docs/robustness.md)\n' $((elapsed / 60)) $((elapsed % 60))
all=$(mktemp)
trap 'rm -f "$all"' EXIT
for arg in "$@"; do
  preset=${arg%%=*}; log=${arg#*=}
  [ -f "$log" ] || continue
  sed -n 's/^ *[0-9]*\/[0-9]* Test *#[0-9]*: \(.*[^ ]\) \.\.\.*\** *\(Passed\|Failed\|\*\*\*[A-Za-z]*\|Not Run\)[^0-9]*\([0-9.]*\) sec$/\3\t'"$preset"'\t\1/p' "$log" >> "$all"
  total=$(grep -E '^Total Test time' "$log" | sed 's/.*= *//' || true)
  printf '   %-8s %s tests, ctest wall %s\n' "$preset" "$(grep -cE '^ *[0-9]+/[0-9]+ Test' "$log")" "${total:-?}"
done
echo "== the ten slowest tests"
sort -t$'\t' -k1,1 -rn "$all" | head -10 | awk -F'\t' '{printf "   %7.1f s  %-7s %s\n", $1, $2, $3}'
