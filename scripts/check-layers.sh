#!/usr/bin/env bash
# Fails when a source includes a header of a room it may not use: the layering runs one way,
# app -> ui -> the rooms -> core (docs/architecture.md). A header "cubedagger/<name>.hpp" is the
# core's; "cubedagger/<room>/..." is that room's (sim/scoop's headers are "cubedagger/scoop/",
# sim/tasks' are "cubedagger/sim/"). tests/ and bench/ may include any room.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"

# Each room and the headers it may include (its own among them).
rooms=(
  "core:core"
  "devices:core devices"
  "vision:core vision"
  "record:core record"
  "sim/tasks:core sim"
  "sim/scoop:core devices vision sim scoop"
  "teachers:core devices sim scoop teachers"
  "session:core devices vision session"
  "ui:core devices vision sim scoop teachers session record ui"
  "app/options:options"
  "app/study:core devices vision sim scoop teachers session record options study"
  "app/cli:core devices vision sim scoop teachers session record options study"
  "app/robot-server:core devices vision sim scoop options"
  "app/tools:core devices vision sim scoop teachers session record options"
  "app/studio:core devices vision sim scoop teachers session record ui options study"
)

bad=0
checked=0
for entry in "${rooms[@]}"; do
  room=${entry%%:*}
  allowed=" ${entry#*:} "
  [ -d "$room" ] || continue
  # grep prints file:line:text; awk names the room each header belongs to and keeps the others.
  if ! grep -rnE '^\s*#\s*include "cubedagger/' "$room" --include='*.cpp' --include='*.hpp' \
    --include='*.h' | awk -v room="$room" -v allowed="$allowed" '
      {
        header = $0
        sub(/^[^"]*"cubedagger\//, "", header)
        sub(/".*$/, "", header)
        owner = index(header, "/") ? substr(header, 1, index(header, "/") - 1) : "core"
        if (index(allowed, " " owner " ") == 0) {
          split($0, at, ":")
          printf "%s:%s: %s includes cubedagger/%s, a header of %s, which %s may not use " \
            "(it may use:%s)\n", at[1], at[2], room, header, owner, room, allowed
          bad = 1
        }
      }
      END { exit bad }' >&2; then
    bad=1
  fi
  checked=$((checked + 1))
done
if [ "$bad" -ne 0 ]; then
  echo "error: an include above goes upward or sideways; move the code to the room that may" \
    "use it, or change the table in scripts/check-layers.sh with docs/architecture.md" >&2
  exit 1
fi
echo "layers: $checked rooms checked, every include goes down"
