#!/usr/bin/env bash
# The simulation study through GNU parallel: emits the study's unfinished runs and feeds them to
# `parallel` (on this machine, or over ssh with --parallel "--sshloginfile hosts.txt"), each
# through run-job.sh (claim, run, DONE), then checks that nothing is left and builds the report.
#
#   scripts/cluster/parallel-study.sh --out STUDY [options] [-- sweep options]
#   scripts/cluster/parallel-study.sh --out study-quick --jobs 2 -- --preset quick
#
# Options:
#   --out DIR            the study directory (on ssh hosts: the same path on a shared file system)
#   --jobs N             runs at once per host (default: the number of cores)
#   --exe PATH           the cubedagger executable (default: build/app/cli/cubedagger)
#   --parallel "ARGS"    extra options for parallel (e.g. "--sshloginfile hosts.txt")
#   --no-report          leave out `cubedagger report`
#
# Resumable by the DONE markers: the same command again emits and runs only what is unfinished
# (a list is emitted afresh each time, so the line numbers of an older joblog do not apply).
# Each invocation keeps parallel's joblog in STUDY/logs/parallel-<time>.joblog.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../.." && pwd)

die() {
  echo "parallel-study: error: $*" >&2
  exit 2
}

out="" jobs=$(nproc) exe="$repo/build/app/cli/cubedagger" report=1
parallel_extra=()
while [ $# -gt 0 ]; do
  case $1 in
    --out) out=$2; shift 2 ;;
    --jobs) jobs=$2; shift 2 ;;
    --exe) exe=$2; shift 2 ;;
    --parallel) read -r -a parallel_extra <<<"$2"; shift 2 ;;
    --no-report) report=0; shift ;;
    --) shift; break ;;
    -h | --help) sed -n '2,18p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) die "unknown option '$1' (see --help; sweep options go after --)" ;;
  esac
done
sweep_args=("$@")
[ -n "$out" ] || die "--out DIR is required"
command -v parallel >/dev/null || die "GNU parallel not found: install Debian's 'parallel' (scripts/install-deps.sh)"
[ -x "$exe" ] || die "$exe is not an executable; build it (scripts/build.sh) or give --exe"
exe=$(cd "$(dirname "$exe")" && pwd)/$(basename "$exe")
mkdir -p "$out/logs"
out=$(cd "$out" && pwd)
since() { awk -v a="$1" -v b="$EPOCHREALTIME" 'BEGIN { printf "%.1f", b - a }'; }
t_start=$EPOCHREALTIME

ts=$(date -u +%Y%m%dT%H%M%SZ)-$$
jobs_file=$out/logs/jobs-$ts.txt
"$exe" sweep --out "$out" "${sweep_args[@]}" --exe "$exe" --emit-jobs "$jobs_file"
n=$(wc -l <"$jobs_file")
if [ "$n" -gt 0 ]; then
  t0=$EPOCHREALTIME
  set +e
  parallel --will-cite --jobs "$jobs" --joblog "$out/logs/parallel-$ts.joblog" \
    "${parallel_extra[@]}" "$here/run-job.sh" {} :::: "$jobs_file"
  rc=$?
  set -e
  echo "parallel-study: $n runs ended after $(since "$t0") s ($rc failed)"
fi

left=$("$exe" sweep --out "$out" "${sweep_args[@]}" --exe "$exe" --emit-jobs - | wc -l)
status=0
if [ "$left" -ne 0 ]; then
  echo "parallel-study: $left runs are not finished (see $out/logs/cluster-ledger.tsv);" \
    "run the same command again to finish them" >&2
  status=1
fi
if [ $report -eq 1 ]; then
  "$exe" report "$out" || status=1
fi
echo "parallel-study: total $(since "$t_start") s"
exit $status
