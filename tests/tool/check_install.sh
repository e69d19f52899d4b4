#!/usr/bin/env bash
# `cmake --install` puts a working stack under a prefix: the executables find their shipped
# files at run time (<prefix>/share/cdhd), not in the source tree.
# Usage: check_install.sh BUILD_DIR
set -euo pipefail
build=$1
prefix=$(mktemp -d)
trap 'rm -rf "$prefix"' EXIT
cmake --install "$build" --prefix "$prefix" >/dev/null
for f in bin/cdhd bin/cdhd-master bin/cdhd-echo share/cdhd/configs/default.yaml \
         share/cdhd/dds/cdhd_profiles.xml share/cdhd/master/master.yaml; do
  [ -e "$prefix/$f" ] || { echo "FAIL: $f not installed"; exit 1; }
done
# Run from a directory with no source tree in reach, with no override in the environment.
cd "$prefix"
unset CDHD_DEPLOY_DIR CDHD_DDS_PROFILES
out=$("$prefix/bin/cdhd" model --pose 0,-40,-10,0,0,0,27.5)
grep -q '"status": "ok"' <<<"$out" || { echo "FAIL: installed cdhd model: $out"; exit 1; }
"$prefix/bin/cdhd-master" --no-dds --duration 0.2 --priority 0 >"$prefix/master.log" 2>&1 ||
  { echo "FAIL: installed cdhd-master:"; cat "$prefix/master.log"; exit 1; }
grep -q "summary:" "$prefix/master.log" || { echo "FAIL: no summary"; cat "$prefix/master.log"; exit 1; }
# A missing deploy directory is a clear error, not a crash.
mv "$prefix/share/cdhd" "$prefix/share/cdhd.moved"
if "$prefix/bin/cdhd" model --pose 0,0,0,0,0,0,27.5 >"$prefix/err.log" 2>&1; then
  echo "FAIL: ran without its deploy directory"; exit 1
fi
grep -q "deploy directory not found" "$prefix/err.log" || { echo "FAIL: unclear error:"; cat "$prefix/err.log"; exit 1; }
echo "ok: installed stack runs from $prefix"
