# Sourced first by every script test (tests/tool/check_*.sh): the test leaves nothing behind.
#
#   . "$(dirname "$0")/no_leftovers.sh"    # before anything else of the script runs
#
# Sourcing it runs the rest of the script again as a child (the same arguments) with a tag
# in its environment (CDHD_TEST_TAG), which every process the test starts inherits, also
# one that outlives its parent (re-parented to init, in a namespace already deleted). When
# the script has ended, the test fails (exit 1; a failing test keeps its own exit status) if
# any of these remain after a grace of CDHD_LEFTOVER_GRACE_S (5) seconds:
#   - a process carrying the tag;
#   - a network namespace (`ip netns`) that did not exist when the test started;
#   - a Fast DDS shared-memory segment (/dev/shm/fastrtps_*, sem.fastrtps_*) that did not
#     exist when the test started and that no process maps or holds open (a segment a live
#     process uses may be another test's or another user's and is not ours to judge).
# Each leftover is named, then removed (processes killed, namespaces and segments deleted),
# so that one failing test does not spoil the next. A process started with a cleared
# environment (env -i) escapes the tag: no test here does that.
if [ -z "${CDHD_TEST_TAG:-}" ]; then
  _nl_grace=${CDHD_LEFTOVER_GRACE_S:-5}
  _nl_tag="cdhd-test-$$-$(date +%s%N)"
  _nl_shm() { (cd /dev/shm 2>/dev/null && ls -d fastrtps_* sem.fastrtps_* 2>/dev/null) | sort; }
  _nl_netns() { command -v ip >/dev/null 2>&1 && ip netns list 2>/dev/null | awk '{print $1}' | sort; }
  _nl_tagged() {  # the pids whose environment holds the tag
    grep -lszxF "CDHD_TEST_TAG=$_nl_tag" /proc/[0-9]*/environ | sed 's|^/proc/\([0-9]*\)/.*|\1|'
  }
  _nl_in_use() {  # _nl_in_use NAME: some process maps /dev/shm/NAME or holds it open
    grep -qsE "/dev/shm/$1( \(deleted\))?\$" /proc/[0-9]*/maps && return 0
    find /proc/[0-9]*/fd -lname "/dev/shm/$1" 2>/dev/null | grep -q .
  }
  _nl_shm_before=$(_nl_shm)
  _nl_netns_before=$(_nl_netns)
  CDHD_TEST_TAG=$_nl_tag bash "$0" "$@"
  _nl_rc=$?
  _nl_found=0
  _nl_procs=""
  for _nl_i in $(seq 1 $((_nl_grace * 10))); do
    _nl_procs=$(_nl_tagged)
    [ -z "$_nl_procs" ] && break
    sleep 0.1
  done
  for _nl_p in $_nl_procs; do
    _nl_found=1
    echo "LEFTOVER process $_nl_p: $(tr '\0' ' ' <"/proc/$_nl_p/cmdline" 2>/dev/null)" \
      "(parent $(awk '{print $4}' "/proc/$_nl_p/stat" 2>/dev/null)," \
      "net namespace $(readlink "/proc/$_nl_p/ns/net" 2>/dev/null))"
    kill -KILL "$_nl_p" 2>/dev/null
  done
  for _nl_n in $(comm -13 <(echo "$_nl_netns_before") <(_nl_netns)); do
    _nl_found=1
    echo "LEFTOVER network namespace $_nl_n"
    ip netns del "$_nl_n" 2>/dev/null
  done
  for _nl_s in $(comm -13 <(echo "$_nl_shm_before") <(_nl_shm)); do
    _nl_in_use "$_nl_s" && continue
    _nl_found=1
    echo "LEFTOVER shared memory /dev/shm/$_nl_s"
    rm -f "/dev/shm/$_nl_s"
  done
  if [ "$_nl_found" = 1 ]; then
    echo "FAIL: the test left the above behind ($(basename "$0"))"
    [ "$_nl_rc" = 0 ] || [ "$_nl_rc" = 77 ] && _nl_rc=1
  fi
  exit "$_nl_rc"
fi
