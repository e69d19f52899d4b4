#!/usr/bin/env bash
# Every repository path the docs name resolves: markdown links and `code` spans in README.md,
# docs/*.md, master/README.md and examples that start with a top-level folder of the repo
# (idl/, common/, device/, master/, remote/, tests/, deploy/, docs/, examples/, cmake/) must
# exist. Paths with placeholders (<dev>, *, {...}) and build-tree paths are skipped.
# Usage: check_doc_links.sh SOURCE_DIR
. "$(dirname "$0")/no_leftovers.sh"  # fails the test if it leaves anything behind
set -euo pipefail
cd "$1"
roots='idl|common|device|master|remote|tests|deploy|docs|examples|cmake'
missing=0
checked=0
for doc in README.md docs/*.md master/README.md CHANGELOG.md; do
  [ -f "$doc" ] || continue
  dir=$(dirname "$doc")
  # Markdown links (relative to the document) and code spans / bare words (relative to the root).
  while IFS= read -r link; do
    case "$link" in http*|\#*|mailto:*|*" "*|*::*) continue ;; esac
    target=${link%%#*}
    [ -n "$target" ] || continue
    checked=$((checked + 1))
    [ -e "$dir/$target" ] || { echo "$doc: link '$link' does not resolve"; missing=$((missing + 1)); }
  done < <(grep -oE '\]\([^)]+\)' "$doc" | sed 's/^](//; s/)$//')
  while IFS= read -r path; do
    path=${path%%:*}
    path=${path%.}
    path=${path%,}
    case "$path" in *'<'*|*'*'*|*'{'*|*'$'*) continue ;; esac
    checked=$((checked + 1))
    [ -e "$path" ] || { echo "$doc: path '$path' does not exist"; missing=$((missing + 1)); }
  done < <(grep -oE "(^|[\` (])($roots)/[A-Za-z0-9_./<>*{}$-]*[A-Za-z0-9_/>*}-]" "$doc" |
           sed -E 's/^[` (]//' | sort -u)
done
if [ "$missing" != 0 ]; then echo "FAIL: $missing doc reference(s) do not resolve"; exit 1; fi
echo "ok: $checked doc references resolve"
