# Fault plan (cdhd-launch --plan deploy/system/faults_kill.yaml, tests/tool/check_system_faults.sh):
# kill -9 each remote node in turn during contact, started again 1 s later. The session
# (master.yaml) repeats every 21 s: the presses are at 4.5-6.5 s and 13.5-18 s of each
# repetition. Each fault: the master holds the source for hold_s, fades it out in
# fade_out_s, fades it in again (fade_in_s) when it is back (rediscovery of a killed
# participant takes 1.5-3 s with the default discovery settings).
duration_s: 42
envelopes: []           # the presses are interrupted by the faults: no force ranges
faults:
  - {node: mapper, action: kill, at_s: 5.0,  down_s: 1.0}   # the first press: robot on tissue
  - {node: echo,   action: kill, at_s: 14.5, down_s: 1.0}   # the spring, in the second press
  - {node: env,    action: kill, at_s: 26.0, down_s: 1.0}   # the repeated first press: the tray
  - {node: robot,  action: kill, at_s: 35.0, down_s: 1.0}   # the mapper's robot, in contact
budgets:
  # This loaded 2-core VM's RT throttling (dmesg "sched: RT throttling activated": the
  # SCHED_FIFO processes used 95 % of a CPU) stalls the master's loop for ~100 ms now and
  # then; its reaction (a drop to pretension, every source faded in again) is checked like
  # a freeze of the master's, and the faults in its window on their rise.
  max_unplanned_stalls: 2
