#!/usr/bin/env bash
# The confirmatory run of the scooping protocol, as pre-registered in docs/results.md
# ("Confirmatory run: pre-registration"): balls in the camera's view, 5 trials per cell,
# 30 teaching episodes of 1800 steps, a test every 5 episodes and 5 final tests, each final test
# repeated with the features of another seed's frame (--control-features other-seed).
#
# Cells, each one `cubedagger scoop-study` study in OUT/<cell>/, run in this order:
#   c3-expert, ev1-expert        C3 (sigma_bar 1) and EV1 (sigma_bar 0.1), the scripted expert
#   c3-blind-expert              C3 trained with --state blind (control b)
#   c3-person, ev1-person, c3white-person   the same conditions taught by the simulated person
# The person cells run only when `cubedagger-scoop-person --criteria` exits 0 (its teacher-alone
# criteria, docs/person.md); otherwise the script says so and leaves them out.
#
# --run 2 is the second registration (docs/results.md, "Second confirmatory run: the balls
# around the robot"): another seed, the balls `around` the robot (the development table's
# layout), 5 trials per cell, and the cells c3-expert, ev1-expert and c3-blind-expert (the last
# added before any of the run's results were read).
#
# Resumable: run the same command again after an interruption. Every trial's tables are written
# after each episode and test, a finished trial has a `done` file and is never redone, an
# interrupted one starts again; finished cells are skipped. OUT/progress.log records each cell's
# start and end with the time.
#
# Usage: scripts/confirmatory-scoop.sh --out DIR [--run 1|2] [--exe PATH] [--person-exe PATH]
#                                      [--jobs N] [--smoke] [--dry-run]
#   --smoke    the same cells at toy sizes (1 trial, 1 episode of 30 steps, small network):
#              checks the plumbing in a minute, measures nothing
#   --dry-run  print the commands and stop
# Exit status: 0 every cell that was to run finished; 1 a cell failed; 2 usage or setup error.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
exe="$here/build/app/cli/cubedagger"
person_exe="$here/build/app/tools/cubedagger-scoop-person"
out=""
jobs=2
smoke=0
dry=0
run=1
while [ $# -gt 0 ]; do
  case "$1" in
    --run) run="$2"; shift 2 ;;
    --exe) exe="$2"; shift 2 ;;
    --person-exe) person_exe="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --jobs) jobs="$2"; shift 2 ;;
    --smoke) smoke=1; shift ;;
    --dry-run) dry=1; shift ;;
    -h|--help) sed -n 2,30p "$0"; exit 0 ;;
    *) echo "confirmatory-scoop: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
if [ -z "$out" ]; then
  echo "confirmatory-scoop: --out DIR is needed (the studies' directory; run again to resume)" >&2
  exit 2
fi
for x in "$exe" "$person_exe"; do
  if [ ! -x "$x" ]; then
    echo "confirmatory-scoop: no executable at $x; build it first (./scripts/build.sh)" >&2
    exit 2
  fi
done

# Each run's seed is pre-registered (docs/results.md) and appeared in no earlier doc or script.
case "$run" in
  1) seed=58307141; balls=in-view; trials=5 ;;
  2) seed=61809274; balls=around; trials=5 ;;
  *) echo "confirmatory-scoop: --run takes 1 or 2, not '$run'" >&2; exit 2 ;;
esac

common=(--state visual --action rate --nll-beta 1 --epochs 10 --balls "$balls" --trials "$trials"
        --episodes 30 --test-every 5 --final-tests 5 --blind-final-tests
        --control-features other-seed --seed "$seed" --jobs "$jobs" --quiet)
criteria=(--criteria)
if [ "$smoke" = 1 ]; then
  common+=(--trials 1 --episodes 1 --steps 30 --test-every 1 --final-tests 1 --hidden 16
           --heads 2 --epochs 1)
  criteria+=(--episodes 1 --steps 30)
fi

# cell name, teacher, then its own options
if [ "$run" = 1 ]; then
  cells=(
    "c3-expert|expert|--conditions C3 --sigma-bar 1"
    "ev1-expert|expert|--conditions EV1 --sigma-bar 0.1"
    "c3-blind-expert|expert|--conditions C3 --sigma-bar 1 --state blind"
    "c3-person|person|--conditions C3 --sigma-bar 1"
    "ev1-person|person|--conditions EV1 --sigma-bar 0.1"
    "c3white-person|person|--conditions C3-white --sigma-bar 1"
  )
else
  cells=(
    "c3-expert|expert|--conditions C3 --sigma-bar 1"
    "ev1-expert|expert|--conditions EV1 --sigma-bar 0.1"
    "c3-blind-expert|expert|--conditions C3 --sigma-bar 1 --state blind"
  )
fi

mkdir -p "$out"
log() { echo "$(date -u +%Y-%m-%dT%H:%M:%SZ) $*" | tee -a "$out/progress.log"; }

person_ok=1
if [ "$dry" = 0 ] && [ "$run" = 1 ]; then
  if nice -n 10 "$person_exe" "${criteria[@]}" > "$out/person-criteria.txt" 2>&1; then
    log "the simulated person meets its teacher-alone criteria: its cells run"
  else
    person_ok=0
    log "the simulated person does not meet its teacher-alone criteria" \
        "($out/person-criteria.txt): its cells are left out"
  fi
fi

failed=0
for cell in "${cells[@]}"; do
  IFS='|' read -r name teacher opts <<< "$cell"
  # --state blind has no image features to replace: its cell has no control tests.
  args=("${common[@]}")
  if [[ "$opts" == *"--state blind"* ]]; then
    filtered=()
    skip=0
    for a in "${args[@]}"; do
      if [ "$skip" = 1 ]; then skip=0; continue; fi
      case "$a" in
        --blind-final-tests) ;;
        --control-features) skip=1 ;;
        --state) skip=1 ;;
        *) filtered+=("$a") ;;
      esac
    done
    args=("${filtered[@]}")
  fi
  # shellcheck disable=SC2206
  cmd=("$exe" scoop-study --out "$out/$name" --teachers "$teacher" "${args[@]}" $opts)
  if [ "$dry" = 1 ]; then
    echo "${cmd[*]}"
    continue
  fi
  if [ "$teacher" = person ] && [ "$person_ok" = 0 ]; then
    log "$name: left out (the person's criteria)"
    continue
  fi
  if [ -f "$out/$name/summary.md" ] && [ -f "$out/$name/cell-done" ]; then
    log "$name: done before, skipped"
    continue
  fi
  log "$name: start: ${cmd[*]}"
  if nice -n 10 "${cmd[@]}" > "$out/$name.log" 2>&1; then
    touch "$out/$name/cell-done"
    log "$name: done"
  else
    log "$name: FAILED (see $out/$name.log; run the same command again to resume)"
    failed=1
  fi
done
exit "$failed"
