#!/usr/bin/env bash
# A tiny study through a real Slurm (munged, slurmctld, two slurmd emulating two nodes, all on
# this machine's loopback), checking what a cluster must not get wrong:
#   1. a task whose run is claimed by another starts nothing;
#   2. two arrays of the same job list submitted at once, one pinned to each node, run every run
#      exactly once between them, and the runs of both nodes merge into the one study directory;
#   3. a task cancelled mid-run (scancel) leaves no finished run behind, nor does a half-written
#      run folder (DONE inside a temporary folder), and the next submission completes it; the
#      study's numbers are those of a plain local sweep of the same plan;
#   4. merge-studies.sh merges studies of nodes without a shared disk without duplicates.
# Needs root and Debian's slurmctld, slurmd, slurm-client and munge (scripts/install-deps.sh);
# fails with the reason when they are missing or a daemon does not start.
# Environment: CUBEDAGGER_EXE (the cubedagger executable), CUBEDAGGER_RESOURCE_DIR;
# CUBEDAGGER_KEEP_FAILED=1 keeps the scratch folder of a failed run.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
scripts=$(cd "$here/../../scripts/cluster" && pwd)
exe=${CUBEDAGGER_EXE:?set CUBEDAGGER_EXE to the cubedagger executable}

fail() {
  echo "FAIL: $*" >&2
  if [ -f "${ledger:-}" ]; then
    echo "--- $ledger" >&2
    cat "$ledger" >&2
  fi
  exit 1
}
t0=$EPOCHREALTIME
check() {  # description, then a command that must succeed
  local what=$1
  shift
  if "$@"; then
    echo "ok: $what ($(awk -v a="$t0" -v b="$EPOCHREALTIME" 'BEGIN { printf "%.1f", b - a }') s)"
  else
    fail "$what"
  fi
}

[ "$(id -u)" -eq 0 ] || fail "slurmd must run as root to start jobs; run the test suite as root (CI does)"
for c in munged slurmctld slurmd sbatch squeue scancel flock python3; do
  command -v "$c" >/dev/null ||
    fail "'$c' is missing: scripts/install-deps.sh installs slurmctld slurmd slurm-client munge"
done

work=$(mktemp -d /tmp/cubedagger-slurm-test.XXXXXX)
# The run the test kills is slowed at its first execution (slow-first-run.sh) so that the kill
# finds it running however fast or loaded the machine is; every other command passes through.
export CUBEDAGGER_REAL_EXE=$exe CUBEDAGGER_SLOW_RUN=runs/pendulum/C3/seed-2 CUBEDAGGER_SLOW_MARK=$work/slowed
exe=$here/slow-first-run.sh
chmod 755 "$work" # munged's socket is inside: every folder above it must be searchable
cluster=$work/c
study=$work/study
cleanup() {
  local rc=$?
  "$scripts/local-slurm.sh" stop "$cluster" || true
  if [ $rc -ne 0 ] && [ -n "${CUBEDAGGER_KEEP_FAILED:-}" ]; then
    echo "kept $work for inspection" >&2
  else
    rm -rf "$work"
  fi
}
trap cleanup EXIT
# One run at a time per node: the two arrays meet on every run and share the list between them.
"$scripts/local-slurm.sh" start "$cluster" --nodes 2 --cpus-per-node 1
export SLURM_CONF=$cluster/slurm.conf

plan=(--tasks pendulum --methods C3 --episodes 4 --max-steps 100 --eval-episodes 1
  --baseline-episodes 2)
ledger=$study/logs/cluster-ledger.tsv
emit() {  # seeds, jobs file
  "$exe" sweep --out "$study" "${plan[@]}" --seeds "$1" --exe "$exe" --emit-jobs "$2" 2>/dev/null
}
wait_array() {  # job id: until none of its tasks is pending or running (at most 120 s)
  for _ in $(seq 600); do
    q=$(squeue -h -r -o '%F') || { sleep 1; continue; }  # the controller is busy
    grep -qx "$1" <<<"$q" || return 0
    sleep 0.2
  done
  fail "array $1 did not finish within 120 s: $(squeue -r)"
}
submit() {  # jobs file, extra sbatch options...
  local jobs=$1
  shift
  sbatch --parsable --array="1-$(wc -l <"$jobs")" --output="$study/logs/slurm-%A_%a.out" \
    --export="ALL,CUBEDAGGER_CLUSTER_SCRIPTS=$scripts" "$@" "$scripts/study.sbatch" "$jobs" |
    cut -d';' -f1
}
events() {  # event [run]: how many ledger lines have it
  awk -F'\t' -v e="$1" -v r="${2:-}" '$2 == e && (r == "" || $3 == r)' "$ledger" | wc -l
}

# 1. A claimed run is left alone: while this shell holds a run's claim, a task for it starts
#    nothing and exits 0 (this is what keeps two tasks from running one run).
mkdir -p "$study/logs" "$study/locks"
emit 2 "$work/jobs1.txt"
check "the plan emits 2 baselines and 2 runs" [ "$(wc -l <"$work/jobs1.txt")" -eq 4 ]
exec 8>"$study/locks/baseline-pendulum-expert.lock"
flock -n 8 || fail "cannot take the claim of baseline-pendulum-expert"
check "a task for a claimed run exits 0" "$scripts/run-job.sh" --index 1 "$work/jobs1.txt"
check "and notes skip-claimed" [ "$(events skip-claimed baseline-pendulum-expert)" -eq 1 ]
check "without starting it" [ "$(events start)" -eq 0 ]
exec 8>&-

# 2. Two arrays of the same list at once, one per node, one in the list's order and one in the
#    reverse: both nodes run runs into the one study, and every run is done exactly once.
tac "$work/jobs1.txt" >"$work/jobs1-reversed.txt"
a=$(submit "$work/jobs1.txt" --nodelist=node1)
b=$(submit "$work/jobs1-reversed.txt" --nodelist=node2)
wait_array "$a"
wait_array "$b"
check "each of the 4 runs finished exactly once (no duplicate execution)" \
  [ "$(awk -F'\t' '$2 == "done"' "$ledger" | cut -f3 | sort | uniq -d | wc -l)" -eq 0 ]
check "4 runs finished in all" [ "$(events "done")" -eq 4 ]
check "the other 4 tasks (and the one above) skipped a claimed or finished run" \
  [ $(($(events skip-claimed) + $(events skip-done))) -eq 5 ]
check "no task failed" [ "$(events failed)" -eq 0 ]
check "both nodes finished runs into the one study" \
  [ "$(awk -F'\t' '$2 == "done" { print $4 }' "$ledger" | sort -u | xargs echo)" = "node1 node2" ]
check "nothing is left to run" [ -z "$(emit 2 -)" ]

# 3. A third seed's run, cancelled while it runs.
emit 3 "$work/jobs2.txt"
check "growing the plan to 3 seeds emits the new run" [ "$(wc -l <"$work/jobs2.txt")" -eq 1 ]
victim=pendulum-C3-seed-2
c=$(submit "$work/jobs2.txt")
started=""
for _ in $(seq 1200); do
  started=$(awk -F'\t' -v r="$victim" '$2 == "start" && $3 == r { print $5, $8 }' "$ledger")
  [ -n "$started" ] && break
  sleep 0.05
done
[ -n "$started" ] || fail "$victim did not start within 60 s"
read -r task wrapper <<<"$started"
# The run takes about a second; scancel needs longer than that to reach it on a loaded machine.
# So the run is held (SIGSTOP) where it is first; Slurm's cancellation sends SIGCONT and SIGTERM.
for _ in $(seq 100); do
  child=$(ps -o pid= --ppid "$wrapper" | xargs echo)
  [ -n "$child" ] && break
  sleep 0.01
done
# (A child that has already ended is no error: the check below tells whether the run finished.)
[ -z "$child" ] || kill -STOP $child 2>/dev/null || true
scancel "$task"
wait_array "$c"
run=$study/runs/pendulum/C3/seed-2
[ ! -e "$run/DONE" ] ||
  fail "$victim finished before scancel reached it (the test's runs are too short for this machine)"
echo "ok: $victim cancelled mid-run (the ledger notes $(events killed "$victim") killed execution)"
check "the cancelled run is emitted again" \
  [ "$(emit 3 - | grep -c -- "--out $run ")" -eq 1 ]
check "and it is the only one" [ "$(emit 3 - | wc -l)" -eq 1 ]
# A kill between writing DONE and renaming the folder leaves DONE inside a temporary folder.
mkdir -p "$run.tmp-99999"
cp -a "$study/runs/pendulum/C3/seed-1/." "$run.tmp-99999/"
check "a half-written run (DONE in its temporary folder) is still emitted" \
  [ "$(emit 3 - | wc -l)" -eq 1 ]
"$exe" report "$study" >/dev/null
check "the report counts the 2 finished runs only, not the killed or half-written one" \
  [ "$(($(wc -l <"$study/runs.csv") - 1))" -eq 2 ]

# The next submission (through the end-to-end script, on the running cluster) completes it.
"$scripts/slurm-study.sh" --existing --out "$study" --exe "$exe" -- "${plan[@]}" --seeds 3 \
  >"$work/resubmit.log" 2>&1 || { cat "$work/resubmit.log"; fail "the resubmission did not finish the study"; }
check "the resubmission finished the cancelled run" [ -e "$run/DONE" ]
check "and removed its stale temporary folder" [ ! -e "$run.tmp-99999" ]
check "every run of the plan finished exactly once" \
  [ "$(awk -F'\t' '$2 == "done"' "$ledger" | cut -f3 | sort | uniq -d | wc -l)" -eq 0 ]
check "5 runs finished in all" [ "$(events "done")" -eq 5 ]
check "the report has 3 runs, each task, method and seed once" \
  [ "$(tail -n +2 "$study/runs.csv" | cut -d, -f1-3 | sort -u | wc -l)" -eq 3 ]
check "and 3 lines" [ "$(($(wc -l <"$study/runs.csv") - 1))" -eq 3 ]

# The cluster changes nothing in the results: a plain local sweep of the same plan gives the
# same numbers, run for run (the headless runs are synchronous, so bit for bit).
"$exe" sweep --out "$work/local" "${plan[@]}" --seeds 3 --jobs 2 --quiet >/dev/null 2>&1 ||
  fail "the local sweep of the same plan failed"
check "a local sweep of the same plan gives the same runs, number for number" \
  diff <(cut -d, -f1-8 "$study/runs.csv") <(cut -d, -f1-8 "$work/local/runs.csv")

# 4. Studies on separate disks: split the finished one into two overlapping halves and merge.
for h in 1 2; do
  mkdir -p "$work/node$h"
  cp -a "$study/study.json" "$study/baselines" "$work/node$h/"
  mkdir -p "$work/node$h/runs/pendulum"
done
mkdir -p "$work/node1/runs/pendulum/C3"
cp -a "$study/runs/pendulum/C3/seed-0" "$work/node1/runs/pendulum/C3/"
cp -a "$study/runs/pendulum/C3" "$work/node2/runs/pendulum/"
mkdir -p "$work/node2/runs/pendulum/C3/seed-7.tmp-4242"
cp -a "$study/runs/pendulum/C3/seed-0/." "$work/node2/runs/pendulum/C3/seed-7.tmp-4242/"
"$scripts/merge-studies.sh" "$work/merged" "$work/node1" "$work/node2" | tee "$work/merge.log"
check "the merge copied 5 runs (3 runs, 2 baselines) and found 3 identical duplicates" \
  grep -q "copied 5 runs into $work/merged; 3 duplicates identical, 0 differing" "$work/merge.log"
check "no temporary folder was merged" [ -z "$(find "$work/merged" -name '*.tmp-*')" ]
"$exe" report "$work/merged" >/dev/null
check "the merged study reports the same 3 runs" \
  diff <(cut -d, -f1-5 "$study/runs.csv") <(cut -d, -f1-5 "$work/merged/runs.csv")
echo "cluster study test: all checks passed"
