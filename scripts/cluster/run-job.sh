#!/usr/bin/env bash
# Runs one command of a `cubedagger sweep --emit-jobs` list, safely beside other machines that
# run the same list into the same study directory (a Slurm array, GNU parallel, a second
# submission of the same list):
#
#   scripts/cluster/run-job.sh 'LINE'                 # LINE: one line of the job list
#   scripts/cluster/run-job.sh --index N JOBS_FILE    # the N-th line (1-based), for arrays
#
# The run is claimed first: an exclusive flock(1) on STUDY/locks/<name>.lock, held for the run's
# whole life and released by the kernel when its holder ends however it ends (a killed job leaves
# no stale claim). A run that another job holds, or that is already finished (its DONE marker
# exists), is skipped with exit 0. Under the claim, temporary folders left by killed executions of
# the same run are removed, then the run starts; it writes into a temporary folder and renames it
# into place with DONE inside, so a run killed at any moment is never counted as finished and the
# next submission of the list runs it again.
#
# Each execution appends to STUDY/logs/cluster-ledger.tsv (time, event, run, node, job, exit code,
# seconds since the task began, pid of this script; the run is its child); events: start, done, failed, killed, skip-done, skip-claimed. The run's output goes to
# STUDY/logs/<name>.log. CUBEDAGGER_NICE (default 0) is added to the run's nice value.
set -uo pipefail

die() {
  echo "run-job: error: $*" >&2
  exit 2
}

if [ "${1:-}" = "--index" ]; then
  [ $# -eq 3 ] || die "usage: run-job.sh --index N JOBS_FILE"
  [[ $2 =~ ^[1-9][0-9]*$ ]] || die "--index takes a positive line number, not '$2'"
  [ -r "$3" ] || die "cannot read the job list $3"
  line=$(sed -n "${2}p" "$3")
  [ -n "$line" ] || die "$3 has no line $2 ($(wc -l <"$3") lines); submit an array of 1-$(wc -l <"$3")"
else
  [ $# -eq 1 ] || die "usage: run-job.sh 'LINE' | run-job.sh --index N JOBS_FILE"
  line=$1
fi

# The line is a shell command written by `cubedagger sweep --emit-jobs` (words quoted by it).
eval "set -- $line" || die "cannot parse the job line: $line"
out=""
prev=""
for a in "$@"; do
  [ "$prev" = "--out" ] && out=$a
  prev=$a
done
[ -n "$out" ] || die "the job line has no --out: $line"
out=${out%/}
case $out in
  */runs/*/*/seed-*)
    study=${out%/runs/*}
    rel=${out#"$study"/runs/}
    name=${rel//\//-}
    ;;
  */baselines/*/*)
    study=${out%/baselines/*}
    rel=${out#"$study"/baselines/}
    name=baseline-${rel//\//-}
    ;;
  *) die "--out $out is not a study's runs/<task>/<method>/seed-<s> or baselines/<task>/<actor>" ;;
esac

node=${SLURMD_NODENAME:-$(hostname -s)}
if [ -n "${SLURM_ARRAY_JOB_ID:-}" ]; then
  job=${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}
elif [ -n "${SLURM_JOB_ID:-}" ]; then
  job=$SLURM_JOB_ID
elif [ -n "${PARALLEL_SEQ:-}" ]; then
  job=parallel-$PARALLEL_SEQ
else
  job=pid-$$
fi
mkdir -p "$study/locks" "$study/logs" || die "cannot write into the study directory $study"
ledger=$study/logs/cluster-ledger.tsv
t0=$EPOCHREALTIME

note() {  # event [exit code]
  # One short line per write: appends from several processes do not interleave.
  printf '%s\t%s\t%s\t%s\t%s\t%s\t%.1f\t%s\n' "$(date -u +%FT%TZ)" "$1" "$name" "$node" "$job" \
    "${2:--}" "$(awk -v a="$t0" -v b="$EPOCHREALTIME" 'BEGIN { print b - a }')" $$ >>"$ledger"
  echo "run-job: $1 $name on $node ($job)${2:+ exit $2}"
}

exec 9>"$study/locks/$name.lock" || die "cannot create the lock $study/locks/$name.lock"
if ! flock -n 9; then
  note skip-claimed
  exit 0
fi
if [ -e "$out/DONE" ]; then
  note skip-done
  exit 0
fi
# Left by killed executions of this run; nobody else can be writing them while we hold the claim.
rm -rf "$out".tmp-*

note start
# Cancelled (scancel, a stopped parallel): noted once the run has ended, which Slurm also signals.
trap 'note killed 143; exit 143' TERM
trap 'note killed 130; exit 130' INT
# The claim's descriptor is inherited by the run: the lock lasts while either process lives.
nice -n "${CUBEDAGGER_NICE:-0}" "$@" >"$study/logs/$name.log" 2>&1
rc=$?
if [ $rc -eq 0 ] && [ -e "$out/DONE" ]; then
  note "done" 0
  exit 0
fi
note failed $rc
echo "run-job: $name failed; last lines of $study/logs/$name.log:" >&2
tail -n 5 "$study/logs/$name.log" >&2
exit $((rc == 0 ? 1 : rc))
