#!/usr/bin/env bash
# Test helper standing in for the cubedagger executable: passes every command through, except the
# first execution of the run whose --out ends in $CUBEDAGGER_SLOW_RUN, which gets 100000 episodes
# instead of the plan's few, so that a test's kill or cancellation surely finds it running (the
# plan's own runs take well under a second, which a loaded machine can outrun). Environment:
# CUBEDAGGER_REAL_EXE (the executable), CUBEDAGGER_SLOW_RUN (the run's folder, e.g.
# runs/pendulum/C3/seed-0), CUBEDAGGER_SLOW_MARK (a directory this makes at the slowed execution).
set -euo pipefail
real=${CUBEDAGGER_REAL_EXE:?set CUBEDAGGER_REAL_EXE to the cubedagger executable}
args=("$@")
if [ "${1:-}" = run ] && [ -n "${CUBEDAGGER_SLOW_RUN:-}" ]; then
  for ((i = 0; i + 1 < ${#args[@]}; ++i)); do
    if [ "${args[i]}" = --out ] && [[ "${args[i + 1]}" == *"$CUBEDAGGER_SLOW_RUN" ]] &&
      mkdir "${CUBEDAGGER_SLOW_MARK:?}" 2>/dev/null; then
      for ((j = 0; j + 1 < ${#args[@]}; ++j)); do
        [ "${args[j]}" != --episodes ] || args[j + 1]=100000
      done
    fi
  done
fi
exec "$real" "${args[@]}"
