#!/usr/bin/env bash
# Re-evaluate the trained policies of a study with other evaluation options, into a new study
# directory that `cubedagger report` reads like any other: the training metrics are copied, each
# policy is deployed again (same evaluation seeds, so the episodes pair with the original ones)
# and the baselines are re-run with the same options. Measures the departures that only change
# the evaluation: the disturbance mode (--disturbance add) and the deployment (--deploy).
#
# Usage: scripts/reevaluate-study.sh [--methods LIST] [--tasks LIST] [--eval-episodes N]
#                                    [--exe PATH] [--jobs N] SRC DST -- EVAL-OPTIONS...
#   --methods LIST  re-evaluate only these conditions (comma-separated); the others are copied
#                   with their original evaluation
#   --tasks LIST    re-evaluate only the runs of these tasks (the others are copied)
#   --eval-episodes N  evaluation episodes per variant (default: the study's own)
#   --jobs N        evaluations at once (default 2); resumable like the sweep: a policy whose
#                   DST directory is finished is skipped
# Example: scripts/reevaluate-study.sh study-quick study-quick-add -- --disturbance add
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
exe="$here/build/app/cli/cubedagger"
methods=""
tasks=""
episodes=""
jobs=2
while [ $# -gt 0 ]; do
  case "$1" in
    --methods) methods="$2"; shift 2 ;;
    --exe) exe="$2"; shift 2 ;;
    --jobs) jobs="$2"; shift 2 ;;
    --tasks) tasks="$2"; shift 2 ;;
    --eval-episodes) episodes="$2"; shift 2 ;;
    -h|--help) sed -n 2,18p "$0"; exit 0 ;;
    --) break ;;
    *) break ;;
  esac
done
if [ $# -lt 3 ] || [ "$3" != "--" ]; then
  echo "usage: scripts/reevaluate-study.sh [--methods LIST] [--tasks LIST] [--eval-episodes N] [--exe PATH] [--jobs N] SRC DST -- EVAL-OPTIONS" >&2
  exit 2
fi
src="$1"; dst="$2"; shift 3
[ -f "$src/study.json" ] || { echo "reevaluate-study: $src is not a study (no study.json)" >&2; exit 2; }
[ -x "$exe" ] || { echo "reevaluate-study: no executable at $exe (build it first)" >&2; exit 2; }
[[ "$jobs" =~ ^[1-9][0-9]*$ ]] || { echo "reevaluate-study: --jobs needs a positive number, not '$jobs'" >&2; exit 2; }
num() { sed -n "s/^ *\"$2\": \\([0-9]*\\).*/\\1/p" "$1" | head -n 1; }
eval_episodes=$(num "$src/study.json" eval_episodes)
if [ -n "$episodes" ]; then
  [[ "$episodes" =~ ^[1-9][0-9]*$ ]] || { echo "reevaluate-study: --eval-episodes needs a positive number, not '$episodes'" >&2; exit 2; }
  eval_episodes="$episodes"
fi
baseline_episodes=$(num "$src/study.json" baseline_episodes)
mkdir -p "$dst"
cp "$src/study.json" "$dst/study.json"
{
  echo "re-evaluation of $src (methods: ${methods:-all}; tasks: ${tasks:-all}; $eval_episodes episodes per variant) with: $*"
  "$exe" build-info
} > "$dst/reevaluation.txt"
selected() {  # selected METHOD TASK
  { [ -z "$methods" ] || [[ ",$methods," == *",$1,"* ]]; } &&
    { [ -z "$tasks" ] || [[ ",$tasks," == *",$2,"* ]]; }
}

for b in "$src"/baselines/*/; do
  task=$(basename "$b")
  for actor in expert zero; do
    out="$dst/baselines/$task/$actor"
    [ -f "$out/DONE" ] && continue
    "$exe" eval --task "$task" --actor "$actor" --episodes "$baseline_episodes" --seed 1000 \
      --out "$out" --force --quiet "$@" > /dev/null
  done
done
for run in "$src"/runs/*/*/seed-*/; do
  [ -f "$run/DONE" ] || continue
  rel=${run#"$src"/}
  method=$(basename "$(dirname "$run")")
  task=$(basename "$(dirname "$(dirname "$run")")")
  out="$dst/$rel"
  [ -f "$out/DONE" ] && continue
  mkdir -p "$out"
  cp "$run/metrics.csv" "$run/run.json" "$out/"
  if selected "$method" "$task"; then
    seed=$(num "$run/run.json" seed)
    # At most $jobs evaluations at once; a failed one leaves no DONE (checked below).
    while [ "$(jobs -rp | wc -l)" -ge "$jobs" ]; do wait -n || true; done
    (
      "$exe" eval --policy "$run/policy.cdp" --episodes "$eval_episodes" --seed "$seed" \
        --out "$out/eval" --force --quiet "$@" > /dev/null
      mv "$out/eval/eval.csv" "$out/eval.csv"
      rm -rf "$out/eval"
      echo finished > "$out/DONE"
    ) &
  else
    cp "$run/eval.csv" "$out/eval.csv"
    echo finished > "$out/DONE"
  fi
done
wait || true
failed=0
for run in "$src"/runs/*/*/seed-*/; do
  [ -f "$run/DONE" ] || continue
  rel=${run#"$src"/}
  if [ ! -f "$dst/$rel/DONE" ]; then
    echo "reevaluate-study: the evaluation of $rel failed; run the same command again to retry it" >&2
    failed=1
  fi
done
[ "$failed" = 0 ] || exit 1
"$exe" report "$dst" > /dev/null
echo "wrote $dst (summary.md, claims.md)"
