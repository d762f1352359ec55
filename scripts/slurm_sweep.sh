#!/usr/bin/env bash
# Runs a bvhlab experiment on a Slurm cluster as a job array of N shards, waits for it and
# merges the shards (docs/experiments.md, "Sweeps on a Slurm cluster").
#
#   scripts/slurm_sweep.sh EXPERIMENT.json OUT --shards N [--bvhlab PATH] [--poll SECONDS]
#                          [--timeout SECONDS] [--attach] [-- SBATCH_OPTION...]
#
# Task I of the array runs `bvhlab run EXPERIMENT --out OUT/shards/I --shard I/N`; the
# tasks are submitted requeueable, and a requeued task resumes its shard (bvhlab run skips
# the configurations it finished). The script polls squeue until no task is left, then
# `bvhlab merge OUT/shards/* --out OUT` writes OUT/results.json and OUT/results.csv.
# OUT/slurm/ keeps the batch script, the job id, each task's log (JOB_TASK.out, every
# attempt appended) and exit status (task-I.rc).
#
# --attach: submit nothing; wait for the job in OUT/slurm/jobid and merge (after --timeout
# ran out, or from another login). Options after `--` go to sbatch (--partition,
# --cpus-per-task, --time, --exclusive ...).
#
# Exit: 0 every shard finished and the merge is complete; 1 a shard failed, ended without
# finishing, or the merge lacks configurations (each said on stderr); 2 usage.
set -uo pipefail

die_usage() { echo "slurm_sweep.sh: $*" >&2; echo "usage: scripts/slurm_sweep.sh EXPERIMENT.json OUT --shards N [--bvhlab PATH] [--poll S] [--timeout S] [--attach] [-- SBATCH_OPTION...]" >&2; exit 2; }
fail() { echo "slurm_sweep.sh: $*" >&2; exit 1; }

experiment="" out="" shards="" bvhlab="" poll=10 timeout=0 attach=0
sbatch_extra=()
positional=()
while [ $# -gt 0 ]; do
  case "$1" in
    --shards) shards="${2-}"; shift 2 || die_usage "--shards needs a value" ;;
    --bvhlab) bvhlab="${2-}"; shift 2 || die_usage "--bvhlab needs a value" ;;
    --poll) poll="${2-}"; shift 2 || die_usage "--poll needs a value" ;;
    --timeout) timeout="${2-}"; shift 2 || die_usage "--timeout needs a value" ;;
    --attach) attach=1; shift ;;
    --) shift; sbatch_extra=("$@"); break ;;
    -h|--help) sed -n '2,20p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    -*) die_usage "unknown option $1" ;;
    *) positional+=("$1"); shift ;;
  esac
done
[ ${#positional[@]} -eq 2 ] || die_usage "expected EXPERIMENT.json and OUT"
experiment="${positional[0]}" out="${positional[1]}"
[[ "$shards" =~ ^[1-9][0-9]*$ ]] || die_usage "--shards N: expected a positive integer, got '$shards'"
[[ "$poll" =~ ^[0-9]+([.][0-9]+)?$ ]] && [ "$poll" != 0 ] || die_usage "--poll S: expected a positive number of seconds, got '$poll'"
[[ "$timeout" =~ ^[0-9]+$ ]] || die_usage "--timeout S: expected whole seconds (0: wait as long as it takes), got '$timeout'"
[ -f "$experiment" ] || die_usage "$experiment: no such experiment file"
for tool in sbatch squeue; do command -v "$tool" >/dev/null || fail "$tool not found: is this a Slurm login node?"; done

# The tasks may start in another directory on another node: every path is made absolute.
if [ -z "$bvhlab" ]; then
  bvhlab=$(command -v bvhlab || true)
  [ -n "$bvhlab" ] || bvhlab="$(cd "$(dirname "$0")/.." && pwd)/build/release/bvhlab"
fi
[ -x "$bvhlab" ] || die_usage "$bvhlab: no bvhlab binary there (give --bvhlab PATH)"
bvhlab=$(realpath "$bvhlab")
experiment=$(realpath "$experiment")
mkdir -p "$out/slurm" "$out/shards" || fail "$out: cannot create it"
out=$(realpath "$out")
logdir="$out/slurm"

if [ "$attach" = 0 ]; then
  # A mistake in the experiment file costs nothing here, not N failed tasks in the queue.
  if ! check=$("$bvhlab" run "$experiment" --dry-run 2>&1 >/dev/null); then
    echo "$check" >&2
    exit 2
  fi
  rm -f "$logdir"/task-*.rc
  task="$logdir/task.sh"
  {
    echo '#!/bin/bash'
    echo "# Written by scripts/slurm_sweep.sh: task I of the array runs shard I of $shards."
    printf 'bvhlab=%q experiment=%q out=%q\n' "$bvhlab" "$experiment" "$out"
    echo "\"\$bvhlab\" run \"\$experiment\" --out \"\$out/shards/\$SLURM_ARRAY_TASK_ID\" --shard \"\$SLURM_ARRAY_TASK_ID/$shards\""
    echo 'rc=$?'
    echo '# Read by slurm_sweep.sh: a task without this file was cancelled, timed out or killed.'
    echo 'echo $rc > "$out/slurm/task-$SLURM_ARRAY_TASK_ID.rc"'
    echo 'exit $rc'
  } > "$task"
  chmod +x "$task"
  name="bvhlab-$(basename "$experiment" .json)"
  job=$(sbatch --parsable --array="1-$shards" --job-name="$name" --requeue --open-mode=append \
               --output="$logdir/%A_%a.out" "${sbatch_extra[@]}" "$task") || fail "sbatch refused the job (above)"
  job="${job%%;*}"  # --parsable: JOBID[;CLUSTER]
  # shards first, then jobid by rename: whoever sees jobid sees both, whole.
  echo "$shards" > "$logdir/shards"
  echo "$job" > "$logdir/jobid.part" && mv "$logdir/jobid.part" "$logdir/jobid"
  echo "slurm_sweep.sh: submitted job array $job ($shards tasks); logs in $logdir" >&2
else
  [ -f "$logdir/jobid" ] || fail "$logdir/jobid: no job to attach to (submit first)"
  job=$(cat "$logdir/jobid")
  [ "$(cat "$logdir/shards" 2>/dev/null)" = "$shards" ] || fail "$out: the job there was submitted with other --shards than $shards"
fi

# Wait until no task of the job is pending, running or completing. squeue is cheaper and
# quicker than `sbatch --wait`; a job purged from slurmctld's memory (MinJobAge) is done.
start=$(date +%s) last="" errors=0
while :; do
  if states=$(squeue -h -j "$job" -o %T 2>"$logdir/squeue.err"); then
    errors=0
    [ -z "$states" ] && break
    now=$(echo "$states" | sort | uniq -c | awk '{printf "%s%s %s", (NR>1?", ":""), $1, tolower($2)}')
    [ "$now" != "$last" ] && echo "slurm_sweep.sh: job $job: $now" >&2
    last="$now"
  elif grep -q "Invalid job id" "$logdir/squeue.err"; then
    break
  elif [ $((errors += 1)) -ge 30 ]; then
    cat "$logdir/squeue.err" >&2
    fail "squeue has failed $errors times in a row; the job may still run: rerun with --attach"
  fi
  if [ "$timeout" != 0 ] && [ $(($(date +%s) - start)) -ge "$timeout" ]; then
    fail "job $job still runs after ${timeout}s; it goes on: rerun with --attach to wait and merge"
  fi
  sleep "$poll"
done

status=0
for ((i = 1; i <= shards; i++)); do
  rc=$(cat "$logdir/task-$i.rc" 2>/dev/null || true)
  case "$rc" in
    0) ;;
    1) echo "slurm_sweep.sh: shard $i/$shards: some configurations failed their checks (see \"valid\"/\"error\" in its results; log $logdir/${job}_$i.out)" >&2; status=1 ;;
    "") echo "slurm_sweep.sh: shard $i/$shards ended without finishing (cancelled, timed out or killed; log $logdir/${job}_$i.out); it resumes where it stopped when run again" >&2; status=1 ;;
    *) echo "slurm_sweep.sh: shard $i/$shards failed with exit $rc (log $logdir/${job}_$i.out)" >&2; status=1 ;;
  esac
done

dirs=()
for ((i = 1; i <= shards; i++)); do [ -f "$out/shards/$i/results.json" ] && dirs+=("$out/shards/$i"); done
[ ${#dirs[@]} -gt 0 ] || fail "no shard wrote its results.json; nothing to merge"
"$bvhlab" merge "${dirs[@]}" --out "$out" || fail "bvhlab merge failed"
grep -q '"complete": true' "$out/results.json" || status=1
exit $status
