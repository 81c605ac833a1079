#!/usr/bin/env bash
# Fails when a C++ source of the project differs from what the repository's .clang-format makes
# of it. Fix with: scripts/check-format.sh --fix
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"
mapfile -t files < <(find app bench core devices record session sim teachers tests ui vision -type f \( -name '*.cpp' -o -name '*.hpp' -o -name '*.h' \) | sort)
if [ "${1:-}" = "--fix" ]; then
  clang-format -i "${files[@]}"
  exit 0
fi
if ! clang-format --dry-run --Werror "${files[@]}"; then
  echo "error: the files above are not formatted; run scripts/check-format.sh --fix" >&2
  exit 1
fi
echo "format: ${#files[@]} files checked"
