#!/usr/bin/env bash
# Does the lock install byte-identically? Installs requirements.lock twice, by `make setup`,
# into a fresh clone of this commit at the same path, and compares a manifest of every
# installed file (sha256, path) outside __pycache__. Exit 0 and "identical" when they match.
#   bash scripts/lock_twice.sh [WORKDIR]      (default /tmp/mjpath-lock-twice)
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
work=${1:-/tmp/mjpath-lock-twice}
rm -rf "$work" && mkdir -p "$work"
git clone -q "$repo" "$work/clone"
manifest() {  # every file the install wrote, hashed; .pyc caches are written on import
  (cd "$work/clone/.venv" && find . -type f -not -path '*/__pycache__/*' -print0 \
    | sort -z | xargs -0 sha256sum)
}
for round in 1 2; do
  rm -rf "$work/clone/.venv"
  (cd "$work/clone" && make -s setup >/dev/null)
  manifest > "$work/manifest$round.txt"
done
echo "$(wc -l < "$work/manifest1.txt") files installed per round"
if diff -q "$work/manifest1.txt" "$work/manifest2.txt" >/dev/null; then
  echo identical
else
  diff "$work/manifest1.txt" "$work/manifest2.txt" | head -20
  exit 1
fi
