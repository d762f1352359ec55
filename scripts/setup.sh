#!/usr/bin/env bash
# Installs whatever is missing of bvhlab's Debian packages; silent when all are there.
set -euo pipefail
packages=(build-essential cmake ninja-build pkg-config git libcgal-dev libembree-dev libopenmesh-dev libtbb-dev
          nlohmann-json3-dev catch2 libcli11-dev libcgal-demo python3-matplotlib python3-jsonschema
          python3-pandas                                # tests: results.csv read back with pandas
          pybind11-dev python3-pybind11 python3-pytest python3-numpy   # the Python module bvhlab and its tests
          slurmctld slurmd slurm-client munge)          # tests: scripts/slurm_sweep.sh on a one-node cluster
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
echo "== setup: installing ${missing[*]} (a minute or a few, with the network)" >&2
sudo=""
[ "$(id -u)" -ne 0 ] && sudo="sudo"
export DEBIAN_FRONTEND=noninteractive
# apt's chatter (debconf notes included) goes to a log, shown only when it fails.
log=$(mktemp)
trap 'rm -f "$log"' EXIT
if ! { $sudo apt-get update -qq && $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"; } >"$log" 2>&1; then
  cat "$log" >&2
  echo "setup: apt-get failed" >&2
  exit 1
fi
