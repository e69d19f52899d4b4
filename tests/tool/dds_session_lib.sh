# Helpers of the multi-process DDS checks (sourced by check_dds_*.sh): start cdhd-master
# (simulated device) and cdhd-echo on one profile and domain, wait for log lines, read
# their spdlog timestamps.
#
# Needs: BUILD (build directory), WORK (scratch directory).

master_bin() { echo "$BUILD/master/cdhd-master"; }
echo_bin() { echo "$BUILD/remote/cdhd-echo"; }

now_s() { date +%s.%N; }

# start_echo LOG PROFILE DOMAIN DEVICE [ARGS...]: starts cdhd-echo in the background; sets
# ECHO_PID.
start_echo() {
  log=$1 profile=$2 domain=$3 device=$4
  shift 4
  "$(echo_bin)" --profile "$profile" --domain "$domain" --device-name "$device" --stiffness 50 \
    --max-force 5 --stream-qos light "$@" >"$log" 2>&1 &
  ECHO_PID=$!
}

# start_master LOG PROFILE DOMAIN DEVICE DURATION [ARGS...]: sets MASTER_PID.
start_master() {
  log=$1 profile=$2 domain=$3 device=$4 duration=$5
  shift 5
  "$(master_bin)" --device sim --enable --duration "$duration" --profile "$profile" \
    --domain "$domain" --device-name "$device" --stream-qos light "$@" >"$log" 2>&1 &
  MASTER_PID=$!
}

# wait_line LOG PATTERN TIMEOUT_S [SKIP_LINES]: waits until a line after the first
# SKIP_LINES lines of LOG matches the extended regex PATTERN; prints that line.
wait_line() {
  log=$1 pattern=$2 timeout=$3 skip=${4:-0}
  deadline=$(echo "$(now_s) + $timeout" | bc)
  while :; do
    line=$(tail -n +"$((skip + 1))" "$log" 2>/dev/null | grep -E -m1 -- "$pattern" || true)
    if [ -n "$line" ]; then
      echo "$line"
      return 0
    fi
    if [ "$(echo "$(now_s) > $deadline" | bc)" = 1 ]; then return 1; fi
    sleep 0.01
  done
}

# line_time LINE: the spdlog timestamp "[YYYY-mm-dd HH:MM:SS.mmm]" of LINE, in epoch seconds.
line_time() {
  stamp=$(echo "$1" | sed -n 's/^\[\([0-9-]* [0-9:.]*\)\].*/\1/p')
  date -d "$stamp" +%s.%N
}

# wait_exit PID TIMEOUT_S: waits for PID (a child of this shell) to end; sets EXIT_RC to its
# exit status (124: still running after the timeout, then it is killed). Not in $(...):
# a subshell cannot wait for this shell's children.
wait_exit() {
  pid=$1 timeout=$2
  deadline=$(echo "$(now_s) + $timeout" | bc)
  while kill -0 "$pid" 2>/dev/null; do
    if [ "$(ps -o stat= -p "$pid" 2>/dev/null | cut -c1)" = Z ]; then break; fi
    if [ "$(echo "$(now_s) > $deadline" | bc)" = 1 ]; then
      kill -KILL "$pid" 2>/dev/null || true
      wait "$pid" 2>/dev/null || true
      EXIT_RC=124
      return 0
    fi
    sleep 0.05
  done
  EXIT_RC=0
  wait "$pid" || EXIT_RC=$?
}

# The participant profiles a default installation offers: every <participant
# profile_name> of the shipped XML except the opt-in shared-memory ones (*.shm).
default_participant_profiles() {
  sed -n 's/.*<participant profile_name="\([^"]*\)".*/\1/p' "$1" | grep -v '\.shm$'
}
