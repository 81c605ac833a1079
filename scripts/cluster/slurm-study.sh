#!/usr/bin/env bash
# The simulation study through Slurm: starts a Slurm cluster on this machine (local-slurm.sh,
# several emulated nodes), emits the study's unfinished runs, submits them as one job array
# (study.sbatch), waits for it, checks that nothing is left, builds the report and stops the
# cluster again.
#
#   scripts/cluster/slurm-study.sh --out STUDY [options] [-- sweep options]
#   scripts/cluster/slurm-study.sh --out study-quick -- --preset quick
#
# Options:
#   --out DIR            the study directory (shared by all nodes)
#   --nodes N            emulated nodes (default 2), --cpus-per-node C (default 1)
#   --existing           submit to the running cluster ($SLURM_CONF or /etc/slurm/slurm.conf)
#                        instead of starting one
#   --exe PATH           the cubedagger executable (default: build/app/cli/cubedagger)
#   --sbatch "ARGS"      extra sbatch options (e.g. "--partition=long --time=2:00:00")
#   --no-report          leave out `cubedagger report`
# Sweep options (after --) choose the plan, as for `cubedagger sweep`.
#
# Running the same command again after an interruption runs only what is not finished. Exit code
# 0 when every run of the plan is finished and the report is written, 1 otherwise.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../.." && pwd)

die() {
  echo "slurm-study: error: $*" >&2
  exit 2
}

out="" nodes=2 cpus=1 existing=0 exe="$repo/build/app/cli/cubedagger" report=1
sbatch_extra=()
while [ $# -gt 0 ]; do
  case $1 in
    --out) out=$2; shift 2 ;;
    --nodes) nodes=$2; shift 2 ;;
    --cpus-per-node) cpus=$2; shift 2 ;;
    --existing) existing=1; shift ;;
    --exe) exe=$2; shift 2 ;;
    --sbatch) read -r -a sbatch_extra <<<"$2"; shift 2 ;;
    --no-report) report=0; shift ;;
    --) shift; break ;;
    -h | --help) sed -n '2,21p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) die "unknown option '$1' (see --help; sweep options go after --)" ;;
  esac
done
sweep_args=("$@")
[ -n "$out" ] || die "--out DIR is required"
[ -x "$exe" ] || die "$exe is not an executable; build it (scripts/build.sh) or give --exe"
exe=$(cd "$(dirname "$exe")" && pwd)/$(basename "$exe")
mkdir -p "$out"
out=$(cd "$out" && pwd)

stamp() { date -u +%FT%TZ; }
t_start=$EPOCHREALTIME
since() { awk -v a="$1" -v b="$EPOCHREALTIME" 'BEGIN { printf "%.1f", b - a }'; }

if [ $existing -eq 1 ]; then
  scontrol ping >/dev/null ||
    die "no Slurm controller answers (scontrol ping, config ${SLURM_CONF:-/etc/slurm/slurm.conf})"
else
  cluster=$(mktemp -d /tmp/cubedagger-slurm.XXXXXX)
  chmod 755 "$cluster"
  trap '"$here/local-slurm.sh" stop "$cluster" >/dev/null 2>&1 || true; rm -rf "$cluster"' EXIT
  t0=$EPOCHREALTIME
  "$here/local-slurm.sh" start "$cluster" --nodes "$nodes" --cpus-per-node "$cpus"
  export SLURM_CONF=$cluster/slurm.conf
  echo "slurm-study: cluster up in $(since "$t0") s"
fi

mkdir -p "$out/logs"
jobs_file=$out/logs/jobs-$(date -u +%Y%m%dT%H%M%SZ)-$$.txt
"$exe" sweep --out "$out" "${sweep_args[@]}" --exe "$exe" --emit-jobs "$jobs_file"
n=$(wc -l <"$jobs_file")
echo "slurm-study: $(stamp) $n unfinished runs in $jobs_file"

if [ "$n" -gt 0 ]; then
  t0=$EPOCHREALTIME
  job=$(sbatch --parsable --array="1-$n" --output="$out/logs/slurm-%A_%a.out" --chdir="$repo" \
    --export="ALL,CUBEDAGGER_CLUSTER_SCRIPTS=$here" "${sbatch_extra[@]}" \
    "$here/study.sbatch" "$jobs_file")
  job=${job%%;*}
  echo "slurm-study: $(stamp) submitted array job $job (1-$n)"
  # Wait until no task of the array is pending or running (polled: `sbatch --wait` looks only
  # every few tens of seconds).
  last=""
  while :; do
    if ! queue=$(squeue -h -r -u "$(id -un)" -o '%F %t'); then
      sleep 2 # the controller is busy; ask again
      continue
    fi
    state=$(awk -v j="$job" '$1 == j { print $2 }' <<<"$queue" | sort | uniq -c | xargs echo)
    [ -n "$state" ] || break
    if [ "$state" != "$last" ]; then
      echo "slurm-study: $(stamp) tasks by state: $state"
      last=$state
    fi
    sleep 1
  done
  echo "slurm-study: $(stamp) the array of $n tasks ended after $(since "$t0") s"
fi

# Which node finished how many runs, from the ledger of all submissions into this study.
if [ -f "$out/logs/cluster-ledger.tsv" ]; then
  echo "slurm-study: runs finished per node (all submissions so far):"
  awk -F'\t' '$2 == "done" { n[$4]++ } END { for (k in n) printf "  %s %d\n", k, n[k] }' \
    "$out/logs/cluster-ledger.tsv" | sort
fi

left=$("$exe" sweep --out "$out" "${sweep_args[@]}" --exe "$exe" --emit-jobs - | wc -l)
status=0
if [ "$left" -ne 0 ]; then
  echo "slurm-study: $left runs are not finished (failed or killed; see $out/logs/cluster-ledger.tsv);" \
    "run the same command again to finish them" >&2
  status=1
fi
if [ $report -eq 1 ]; then
  t0=$EPOCHREALTIME
  "$exe" report "$out" || status=1
  echo "slurm-study: report in $(since "$t0") s"
fi
echo "slurm-study: $(stamp) total $(since "$t_start") s"
exit $status
