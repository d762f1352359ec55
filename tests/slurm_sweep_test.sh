#!/usr/bin/env bash
# scripts/slurm_sweep.sh on a real one-node Slurm cluster started here (ctest).
#
#   tests/slurm_sweep_test.sh BVHLAB SOURCE_DIR
#
# Starts munged, slurmctld -D and slurmd -D from Debian's packages in a temporary
# directory (no systemd, private ports and munge socket), runs an 8-configuration sweep
# as a 2-task array through the script, requeues task 1 part way (stopped once it has
# written a configuration, then `scontrol requeue`) and checks that its second attempt
# measures none of what the first finished, that the merge equals an unsharded run apart
# from timings, and that the daemons it started are gone at the end (trap, even on
# failure). What each slurm.conf line is for is said beside it.
set -euo pipefail

bvhlab=$(realpath "$1")
src=$(realpath "$2")
fail() { echo "FAIL: $*" >&2; exit 1; }

for tool in munged slurmctld slurmd sbatch squeue scontrol scancel sinfo; do
  command -v "$tool" >/dev/null || fail "$tool not found; scripts/setup.sh installs slurmctld slurmd slurm-client munge"
done
python=/usr/bin/python3

tmp=$(mktemp -d /tmp/bvhlab_slurm_test.XXXXXX)
pids=()     # daemons started here, in start order
sweep_pid=""
# Nothing of an outer cluster (a CI job that itself runs under Slurm) reaches this one.
for v in $(compgen -e | grep -E '^(SLURM|SBATCH|SQUEUE|SINFO|SCONTROL|SCANCEL)_' || true); do unset "$v"; done
export SLURM_CONF="$tmp/slurm.conf"

cleanup() {
  local rc=$?
  set +e
  [ -n "$sweep_pid" ] && kill "$sweep_pid" 2>/dev/null && wait "$sweep_pid" 2>/dev/null
  # Jobs first, so that no step outlives slurmd; then the daemons, newest first.
  if [ -f "$tmp/slurm.conf" ] && [ ${#pids[@]} -gt 1 ]; then
    scancel --quiet --user="$(id -un)" 2>/dev/null  # this cluster's jobs: it is ours alone
    for _ in $(seq 50); do [ -z "$(squeue -h -o %i 2>/dev/null)" ] && break; sleep 0.1; done
  fi
  for ((k = ${#pids[@]} - 1; k >= 0; k--)); do kill "${pids[k]}" 2>/dev/null; done
  for p in "${pids[@]}"; do
    for _ in $(seq 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    kill -0 "$p" 2>/dev/null && { echo "cleanup: pid $p ignored SIGTERM; killing it" >&2; kill -KILL "$p"; }
    wait "$p" 2>/dev/null
  done
  if [ $rc -ne 0 ]; then
    for f in "$tmp"/log/*.log "$tmp"/sweep/slurm/*.out "$tmp"/sweep.err; do
      [ -f "$f" ] && { echo "---- $f (last 30 lines)"; tail -n 30 "$f"; }
    done >&2
  fi
  rm -rf "$tmp"
  exit $rc
}
trap cleanup EXIT
trap 'exit 130' INT TERM

chmod 0755 "$tmp"  # munged wants every folder above its socket open to all
mkdir -p "$tmp/munge" "$tmp/state" "$tmp/spool" "$tmp/log"
chmod 0755 "$tmp/munge"  # munged refuses a socket folder others may write, clients need to reach it
dd if=/dev/urandom of="$tmp/munge/munge.key" bs=1024 count=1 status=none
chmod 0400 "$tmp/munge/munge.key"
force=()
[ "$(id -u)" -eq 0 ] && force=(--force)  # munged will not run as root without it
munged "${force[@]}" --foreground --socket="$tmp/munge/munge.socket.2" --key-file="$tmp/munge/munge.key" \
       --log-file="$tmp/log/munged.log" --pid-file="$tmp/munge/munged.pid" --seed-file="$tmp/munge/munged.seed" > "$tmp/log/munged.out" 2>&1 &
pids+=($!)
for _ in $(seq 100); do [ -S "$tmp/munge/munge.socket.2" ] && break; sleep 0.1; done
[ -S "$tmp/munge/munge.socket.2" ] || fail "munged did not start: $(cat "$tmp/log/munged.log" 2>/dev/null)"

# Two free ports, so that this cluster never meets another one on this machine.
read -r ctld_port d_port < <("$python" -c '
import socket
s = [socket.socket() for _ in range(2)]
for x in s: x.bind(("127.0.0.1", 0))
print(*[x.getsockname()[1] for x in s])')

cat > "$tmp/slurm.conf" <<EOF
ClusterName=bvhlabtest
SlurmctldHost=localhost
# NodeName=localhost works whatever this machine's hostname
NodeName=localhost CPUs=$(nproc) State=UNKNOWN
PartitionName=test Nodes=localhost Default=YES MaxTime=INFINITE State=UP
SlurmUser=$(id -un)
SlurmctldPort=$ctld_port
SlurmdPort=$d_port
AuthType=auth/munge
AuthInfo=socket=$tmp/munge/munge.socket.2
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/log/slurmctld.log
SlurmdLogFile=$tmp/log/slurmd.log
# No systemd, no cgroup hierarchy of our own: the cgroup default fails every job.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
# cons_tres runs the two tasks side by side; select/linear would run them one at a time.
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/builtin
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
ReturnToService=2
# A request larger than the node fails at once instead of waiting forever.
EnforcePartLimits=ALL
JobRequeue=1
KillWait=2
EOF
slurmctld -D -f "$tmp/slurm.conf" > "$tmp/log/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -f "$tmp/slurm.conf" > "$tmp/log/slurmd.out" 2>&1 &
pids+=($!)
for _ in $(seq 200); do
  [ "$(sinfo -h -o %T 2>/dev/null)" = idle ] && break
  sleep 0.1
done
[ "$(sinfo -h -o %T 2>/dev/null)" = idle ] || fail "the node did not come up idle in 20 s"

# Shard 1 takes configurations 0, 2, 4, 6: two on a small scene, then two slower ones, so
# that it is stopped part way.
exp="$tmp/eight.json"
cat > "$exp" <<'EOF'
{"name": "eight", "scenes": ["proc:random:n=2000", "proc:random:n=60000"], "pipelines": ["median", "lbvh"],
 "threads": [1, 2], "rays": ["primary"], "primary_width": 16, "runs": 1}
EOF
"$bvhlab" run "$exp" --out "$tmp/full" --quiet || fail "the unsharded run failed"

# Stands in for bvhlab in the tasks: the first attempt of task 1 is stopped as soon as it
# has written a configuration's run file and waits there to be killed by the requeue
# (Slurm sends SIGCONT before SIGTERM, so it may finish one more); the second attempt
# lists the run files it starts from.
runs1="$tmp/sweep/shards/1/runs"
cat > "$tmp/bvhlab_wrapper" <<EOF
#!/usr/bin/env bash
if [ "\$SLURM_ARRAY_TASK_ID" = 1 ] && [ "\${SLURM_RESTART_COUNT:-0}" = 0 ]; then
  "$bvhlab" "\$@" & pid=\$!
  until compgen -G "$runs1/*.json" >/dev/null || ! kill -0 \$pid 2>/dev/null; do sleep 0.01; done
  kill -STOP \$pid
  # Written aside and renamed, so that the test never reads a file still empty.
  ls "$runs1" | grep -c '[.]json\$' > "$tmp/stopped.part"
  mv "$tmp/stopped.part" "$tmp/stopped"
  wait \$pid
  exit \$?
fi
[ "\$SLURM_ARRAY_TASK_ID" = 1 ] && ls -l --time-style=full-iso "$runs1/"*.json > "$tmp/restarted"
exec "$bvhlab" "\$@"
EOF
chmod +x "$tmp/bvhlab_wrapper"

start=$(date +%s)
bash "$src/scripts/slurm_sweep.sh" "$exp" "$tmp/sweep" --shards 2 --bvhlab "$tmp/bvhlab_wrapper" --poll 0.3 \
     --timeout 120 -- --cpus-per-task=1 > "$tmp/sweep.out" 2> "$tmp/sweep.err" &
sweep_pid=$!

for _ in $(seq 600); do [ -f "$tmp/stopped" ] && break; sleep 0.1; done
[ -f "$tmp/stopped" ] || fail "task 1 never wrote a run file"
for _ in $(seq 100); do [ -f "$tmp/sweep/slurm/jobid" ] && break; sleep 0.1; done
job=$(cat "$tmp/sweep/slurm/jobid")
stopped_files=$(cat "$tmp/stopped")
[[ "$stopped_files" =~ ^[0-9]+$ ]] || fail "task 1 wrote '$stopped_files' as its count of run files"
[ "$stopped_files" -lt 4 ] || fail "task 1 had finished its 4 configurations before it could be stopped"
scontrol requeue "${job}_1"
# A requeued job waits about two minutes before it may start again: not here.
for _ in $(seq 100); do
  [ "$(squeue -h -j "${job}_1" -o %T 2>/dev/null)" = PENDING ] && break
  sleep 0.1
done
scontrol update jobid="${job}_1" StartTime=now

sweep_rc=0
wait "$sweep_pid" || sweep_rc=$?
sweep_pid=""
[ $sweep_rc -eq 0 ] || fail "slurm_sweep.sh exited $sweep_rc: $(cat "$tmp/sweep.err")"

# The requeued attempt measured only what the first had not finished, and left the run
# files of the first untouched.
[ -f "$tmp/restarted" ] || fail "task 1 was not started again after the requeue"
done_before=$(wc -l < "$tmp/restarted")
log="$tmp/sweep/slurm/${job}_1.out"
grep -q "4 results ($((4 - done_before)) measured now, $done_before from earlier runs)" "$log" ||
  fail "task 1's second attempt did not resume from its $done_before run files: $(grep 'results (' "$log" || echo 'no summary line')"
[ "$(ls -l --time-style=full-iso "$runs1/"*.json | grep -c -F -x -f "$tmp/restarted")" = "$done_before" ] ||
  fail "a run file written before the requeue was written again"

"$python" - "$tmp/full/results.json" "$tmp/sweep/results.json" <<'EOF' || fail "the merged sweep differs from the unsharded run"
import json, sys

def strip(r):
    """A result without what depends on the clock or the process."""
    r = dict(r)
    r.pop("tool", None)
    r.pop("embree_native", None)
    b = r["build"] = dict(r["build"])
    for k in ("time_ms", "peak_rss_bytes", "embree_call_ms"):
        b.pop(k, None)
    b["stages"] = [{k: v for k, v in s.items() if k not in ("time_ms", "parts")} for s in b.get("stages", [])]
    if "layout" in r:
        r["layout"] = {k: v for k, v in r["layout"].items() if k != "collapse_ms"}
    r["rays"] = {n: {k: v for k, v in s.items() if not k.startswith(("time_ms", "mrays_per_s"))}
                 for n, s in r.get("rays", {}).items()}
    return r

full, merged = (json.load(open(p)) for p in sys.argv[1:])
assert merged["complete"] is True and merged["shard"] == "merged", (merged["complete"], merged["shard"])
a, b = [list(map(strip, x["results"])) for x in (full, merged)]
assert len(a) == len(b) == 8, (len(a), len(b))
for i, (x, y) in enumerate(zip(a, b)):
    if x != y:
        diff = sorted(k for k in set(x) | set(y) if x.get(k) != y.get(k))
        sys.exit(f"result {i} differs in {diff}")
EOF
[ -f "$tmp/sweep/results.csv" ] || fail "no results.csv beside the merged results.json"
# --attach to the finished job: nothing to wait for, the same merge again.
cp "$tmp/sweep/results.json" "$tmp/merged_first.json"
bash "$src/scripts/slurm_sweep.sh" "$exp" "$tmp/sweep" --shards 2 --bvhlab "$bvhlab" --attach --poll 0.3 \
     > "$tmp/attach.out" 2>&1 || fail "--attach to the finished job failed: $(cat "$tmp/attach.out")"
cmp -s "$tmp/sweep/results.json" "$tmp/merged_first.json" || fail "--attach merged something else"
echo "ok: 2-task array; task 1 stopped after $stopped_files of its 4 configurations, requeued, resumed from $done_before; merged equal to the unsharded run; $(($(date +%s) - start)) s"
