# Fault plan (cdhd-launch --plan deploy/system/faults_freeze.yaml,
# tests/tool/check_system_faults.sh): every node, the master included, frozen (SIGSTOP) for
# 0.1 s, 1 s and 5 s (SIGCONT after down_s), one at a time. No crash anywhere (every node
# exits 0 at the end), and no resumption at full force: the master fades a source in again
# after it was silent beyond hold_s, and after its own stall (a gap of more than
# loop.stall_periods) it fades every source out and in again. The session repeats every 21 s.
# The 5 s freezes stay within the participants' 10 s lease (deploy/dds/cdhd_profiles.xml): no
# peer drops the frozen participant, so nothing has to be re-discovered (docs/system.md).
duration_s: 72
envelopes: []
faults:
  - {node: env,    action: stop, at_s: 5.0,  down_s: 1.0}   # pressing the tray (first press)
  - {node: env,    action: stop, at_s: 8.0,  down_s: 0.1}
  - {node: env,    action: stop, at_s: 9.0,  down_s: 5.0}
  - {node: robot,  action: stop, at_s: 16.0, down_s: 0.1}   # second press
  - {node: robot,  action: stop, at_s: 17.0, down_s: 1.0}
  - {node: robot,  action: stop, at_s: 19.0, down_s: 5.0}
  - {node: mapper, action: stop, at_s: 26.0, down_s: 1.0}   # the repeated first press
  - {node: mapper, action: stop, at_s: 29.0, down_s: 0.1}
  - {node: echo,   action: stop, at_s: 30.5, down_s: 0.1}
  - {node: echo,   action: stop, at_s: 31.5, down_s: 5.0}
  - {node: echo,   action: stop, at_s: 38.5, down_s: 1.0}   # second press
  - {node: master, action: stop, at_s: 47.0, down_s: 0.1}   # third first press: in contact
  - {node: master, action: stop, at_s: 49.0, down_s: 5.0}
  - {node: mapper, action: stop, at_s: 57.0, down_s: 5.0}   # 3 s after the master's 5 s
  - {node: master, action: stop, at_s: 68.0, down_s: 1.0}   # fourth first press
budgets:
  # This loaded 2-core VM's RT throttling (dmesg "sched: RT throttling activated": the
  # SCHED_FIFO processes used 95 % of a CPU) stalls the master's loop for ~100 ms now and
  # then; its reaction (a drop to pretension, every source faded in again) is checked like
  # a freeze of the master's, and the faults in its window on their rise.
  max_unplanned_stalls: 2
