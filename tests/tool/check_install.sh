#!/usr/bin/env bash
# `cmake --install` puts a working stack and an SDK under a prefix: the executables find
# their shipped files at run time (<prefix>/share/cdhd), not in the source tree; the
# libraries, headers, find_package(cdhd) config and pkg-config file build the examples
# (examples/, installed under share/doc/cdhd/examples) against the install tree alone, and
# the examples run against an installed cdhd-master on loopback DDS (docs/sdk.md).
# Usage: check_install.sh BUILD_DIR
. "$(dirname "$0")/no_leftovers.sh"  # fails the test if it leaves anything behind
set -euo pipefail
build=$(realpath "$1")
# A prefix of this build directory's own, the same on every run: the examples' compile lines
# (paths, the profiles path they embed) repeat, so ccache serves a re-run.
prefix=${TMPDIR:-/tmp}/cdhd_install_$(echo "$build" | md5sum | cut -c1-12)
rm -rf "$prefix"
mkdir -p "$prefix"
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null || true; done
  rm -rf "$prefix"
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*"
  for f in "$prefix"/*.log; do [ -e "$f" ] && { echo "--- $f"; tail -n 30 "$f"; }; done
  exit 1
}
cmake --install "$build" --prefix "$prefix" >/dev/null
libdir=$(ls -d "$prefix"/lib*/cmake/cdhd | sed 's|/cmake/cdhd$||')
for f in bin/cdhd bin/cdhd-master bin/cdhd-echo share/cdhd/configs/default.yaml \
         share/cdhd/dds/cdhd_profiles.xml share/cdhd/master/master.yaml \
         include/cdhd/common/messages.hpp include/cdhd/common/dds.hpp \
         include/cdhd/common/version.hpp include/cdhd/common/version_config.hpp \
         include/cdhd/idl/haptic.h include/cdhd/idl/hapticPubSubTypes.h \
         include/cdhd/device/model.hpp share/doc/cdhd/LICENSE \
         share/doc/cdhd/examples/spring_source/main.cpp; do
  [ -e "$prefix/$f" ] || fail "$f not installed"
done
for f in cmake/cdhd/cdhdConfig.cmake cmake/cdhd/cdhdConfigVersion.cmake pkgconfig/cdhd.pc \
         libcdhd_base.a libcdhd_dds.a libcdhd_idl.a libcdhd_device.a libcdhd_model.a libcdhd_sim_device.a \
         libcdhd_drives.a libcdhd_remote.a; do
  [ -e "$libdir/$f" ] || [ -e "$libdir/${f%.a}.so" ] || fail "$libdir/$f not installed"
done
version=$(sed -n 's/^project(cdhd VERSION \([0-9.]*\).*/\1/p' "$(dirname "$0")/../../CMakeLists.txt")
pc=$(PKG_CONFIG_PATH="$libdir/pkgconfig" pkg-config --modversion cdhd)
[ "$pc" = "$version" ] || fail "pkg-config cdhd version '$pc', the project's is '$version'"
pc_include=$(PKG_CONFIG_PATH="$libdir/pkgconfig" pkg-config --cflags-only-I cdhd | tr ' ' '\n' | sed -n '1s/^-I//p')
[ "$(realpath "$pc_include")" = "$(realpath "$prefix/include")" ] ||
  fail "pkg-config cdhd: include dir '$pc_include' is not the prefix's"

# Run from a directory with no source tree in reach, with no override in the environment.
cd "$prefix"
unset CDHD_DEPLOY_DIR CDHD_DDS_PROFILES
out=$("$prefix/bin/cdhd" model --pose 0,-40,-10,0,0,0,27.5)
grep -q '"status": "ok"' <<<"$out" || fail "installed cdhd model: $out"
# Every installed binary answers --version with its name and the project's version.
for b in "$prefix"/bin/*; do
  [ -x "$b" ] && [ -f "$b" ] || continue
  case "$b" in *.py | *.sh) continue ;; esac
  v=$("$b" --version 2>&1) && [ "$v" = "$(basename "$b") $version" ] || fail "$(basename "$b") --version: $v"
done
"$prefix/bin/cdhd-master" --no-dds --duration 0.2 --priority 0 >"$prefix/master.log" 2>&1 ||
  fail "installed cdhd-master"
grep -q "summary:" "$prefix/master.log" || fail "no summary"

# The examples, each a standalone CMake project, built against the install tree only (one
# configure of the three, no optimisation (the quickest compile), ccache when present).
mkdir -p "$prefix/ex"
cat >"$prefix/ex/CMakeLists.txt" <<CM
cmake_minimum_required(VERSION 3.22)
project(cdhd_examples LANGUAGES CXX)
foreach(e spring_source pose_logger state_client)
  add_subdirectory($prefix/share/doc/cdhd/examples/\${e} \${e})
endforeach()
CM
launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
export CCACHE_BASEDIR=$prefix CCACHE_NOHASHDIR=1
cmake -S "$prefix/ex" -B "$prefix/ex/build" -DCMAKE_BUILD_TYPE= \
  -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF "${launcher[@]}" \
  >"$prefix/examples-configure.log" 2>&1 || fail "examples: configure against the install tree"
cmake --build "$prefix/ex/build" -j2 >"$prefix/examples-build.log" 2>&1 ||
  fail "examples: build against the install tree"
grep -q "$build" "$prefix/ex/build/CMakeCache.txt" && fail "examples found the build tree"
ex=$prefix/ex/build
for e in spring_source/spring_source pose_logger/pose_logger state_client/state_client; do
  help=$("$ex/$e" --help) && grep -q -- "--domain" <<<"$help" || fail "$e --help: $help"
  v=$("$ex/$e" --version) && [ "$v" = "${e#*/} $version" ] || fail "$e --version: $v"
done

# Against an installed master (simulated device, enabled) on loopback, a unique device name:
# the pose logger receives poses, the spring answers them, the master accepts the answers,
# and the state client's disable is confirmed and its resume (not paused) refused.
domain=$((150 + $$ % 80))
dev=install$$
common=(--profile cdhd.participant.loopback --domain "$domain")
"$prefix/bin/cdhd-master" --device sim --enable --priority 0 --duration 30 "${common[@]}" \
  --device-name "$dev" >"$prefix/master-dds.log" 2>&1 &
pids+=($!)
master=$!
for _ in $(seq 200); do  # up to 20 s for the master to come up on a loaded machine
  grep -q "loop thread" "$prefix/master-dds.log" 2>/dev/null && break
  sleep 0.1
done
"$ex/pose_logger/pose_logger" "${common[@]}" --device-name "$dev" --duration 6 --every 500 \
  >"$prefix/pose_logger.log" 2>&1 &
pids+=($!)
logger=$!
"$ex/spring_source/spring_source" "${common[@]}" --device-name "$dev" --duration 2 \
  --anchor 0,-0.04,-0.01 --stiffness 50 >"$prefix/spring.log" 2>&1 || fail "spring_source"
wait "$logger" || fail "pose_logger received no pose"
grep -q '"position_m"' "$prefix/pose_logger.log" || fail "pose_logger printed no pose"
answered=$(sed -n 's/.*answered \([0-9]*\),.*/\1/p' "$prefix/spring.log")
[ "${answered:-0}" -gt 0 ] || fail "the spring answered no pose"
# A master driven into FAULT by an overloaded machine (the simulated drives time out) rightly
# refuses disable: the client must then say so, with the state.
rc=0
"$ex/state_client/state_client" disable "${common[@]}" --device-name "$dev" --timeout 10 \
  >"$prefix/state.log" 2>&1 || rc=$?
if [ "$rc" = 0 ]; then
  grep -q "disable: confirmed, state DISABLED" "$prefix/state.log" || fail "disable: $(cat "$prefix/state.log")"
else
  [ "$rc" = 5 ] && grep -q "disable: refused, state FAULT" "$prefix/state.log" ||
    fail "disable: exit $rc: $(cat "$prefix/state.log")"
  echo "note: the master was in FAULT ($(cat "$prefix/state.log")); disable refused as it must"
fi
rc=0
"$ex/state_client/state_client" resume "${common[@]}" --device-name "$dev" --timeout 10 \
  >"$prefix/state.log" 2>&1 || rc=$?
[ "$rc" = 5 ] || fail "resume while disabled: exit $rc, expected 5 (refused)"
kill -INT "$master"
# A master that ended in FAULT (an overloaded machine) exits 1, and says so.
rc=0
wait "$master" || rc=$?
[ "$rc" = 0 ] || { [ "$rc" = 1 ] && grep -q "the run ended in FAULT" "$prefix/master-dds.log"; } ||
  fail "cdhd-master exit $rc"
accepted=$(sed -n "s/.*source 'echo' (id 1): accepted \([0-9]*\),.*/\1/p" "$prefix/master-dds.log")
[ "${accepted:-0}" -gt 0 ] || fail "the master accepted no spring force"
echo "examples: spring answered $answered poses, master accepted $accepted; state client ok"

# A missing deploy directory is a clear error, not a crash.
mv "$prefix/share/cdhd" "$prefix/share/cdhd.moved"
rc=0
"$prefix/bin/cdhd" model --pose 0,0,0,0,0,0,27.5 >"$prefix/err.log" 2>&1 || rc=$?
[ "$rc" = 1 ] || fail "without its deploy directory: exit $rc, expected 1 (an error, not a crash)"
grep -q "deploy directory not found" "$prefix/err.log" || fail "unclear error: $(cat "$prefix/err.log")"
echo "ok: installed stack and SDK run from $prefix"
