# Fault plan (cdhd-launch --plan deploy/system/faults_freeze_mapper.yaml; opt-in in
# tests/tool/check_system_faults.sh: CDHD_LONG_TESTS=1 or the `mapper5` argument): the mapper
# frozen (SIGSTOP) for 5 s during the repeated first press, beyond the 2 s participant lease.
# Known defect (docs/system.md, "Faults"): after this freeze the launcher sometimes never
# hears the mapper's status again and the master does not get the mapper back at full weight
# before the run ends; it is kept out of the default freeze plan until that is understood.
duration_s: 40
envelopes: []
faults:
  - {node: mapper, action: stop, at_s: 26.0, down_s: 5.0}
budgets:
  max_unplanned_stalls: 2
