#!/usr/bin/env bash
# Merges study directories written on machines without a shared file system into one:
#
#   scripts/cluster/merge-studies.sh DEST SRC...
#
# Copies every finished run (runs/<task>/<method>/seed-<s> and baselines/<task>/<actor> holding
# DONE) that DEST lacks; each is copied into a temporary folder beside its place and renamed into
# place, so an interrupted merge leaves no half-copied run. A run DEST already has is left as it
# is and counted as a duplicate (with whether its files are identical); temporary folders of
# unfinished or killed runs are never copied. The studies must share their plan's lengths
# (study.json: episodes, max_steps, eval_episodes, baseline_episodes). Logs are copied where DEST
# has none of that name, and the SRC ledgers are appended to DEST's.
set -euo pipefail

die() {
  echo "merge-studies: error: $*" >&2
  exit 2
}
[ $# -ge 2 ] || die "usage: merge-studies.sh DEST SRC..."
dest=$1
shift
mkdir -p "$dest"

plan_key() {  # the plan's lengths, one line
  grep -E '"(episodes|max_steps|eval_episodes|baseline_episodes)"' "$1" | tr -d ' \n'
}

copied=0 same=0 differ=0
for src in "$@"; do
  [ -f "$src/study.json" ] || die "$src is not a study directory (no study.json)"
  if [ -f "$dest/study.json" ]; then
    [ "$(plan_key "$src/study.json")" = "$(plan_key "$dest/study.json")" ] ||
      die "$src and $dest were planned with other lengths; their runs are not comparable:
  $src: $(plan_key "$src/study.json")
  $dest: $(plan_key "$dest/study.json")"
  else
    cp "$src/study.json" "$dest/study.json"
  fi
  while IFS= read -r -d '' done_file; do
    run=${done_file%/DONE}
    rel=${run#"$src"/}
    case $rel in *.tmp-*) continue ;; esac
    if [ -e "$dest/$rel/DONE" ]; then
      if diff -rq -x run.json "$run" "$dest/$rel" >/dev/null 2>&1; then
        same=$((same + 1))
      else
        differ=$((differ + 1))
        echo "merge-studies: duplicate $rel differs from $dest's copy; kept $dest's" >&2
      fi
      continue
    fi
    [ ! -e "$dest/$rel" ] || die "$dest/$rel exists without DONE; remove it and merge again"
    mkdir -p "$(dirname "$dest/$rel")"
    tmp=$dest/$rel.tmp-merge-$$
    rm -rf "$tmp"
    cp -a "$run" "$tmp"
    mv -T "$tmp" "$dest/$rel"
    copied=$((copied + 1))
  done < <(find "$src/runs" "$src/baselines" -mindepth 3 -maxdepth 4 -name DONE -type f -print0 2>/dev/null)
  if [ -d "$src/logs" ]; then
    mkdir -p "$dest/logs"
    for f in "$src"/logs/*; do
      [ -f "$f" ] || continue
      b=$(basename "$f")
      if [ "$b" = cluster-ledger.tsv ]; then
        cat "$f" >>"$dest/logs/cluster-ledger.tsv"
      elif [ ! -e "$dest/logs/$b" ]; then
        cp -a "$f" "$dest/logs/$b"
      fi
    done
  fi
done
echo "merge-studies: copied $copied runs into $dest; $same duplicates identical, $differ differing (kept $dest's)"
