# Fault plan (cdhd-launch --plan deploy/system/faults_wire.yaml, tests/tool/check_system_wire.sh):
# the two wire faults, from a process of the plan's own (action: process, cdhd-wire-fault):
# a second writer as source 1 (the echo's id) during the first press, then a flood of random
# source ids during the second. The master refuses both (docs/dds.md, "A hostile or duplicated
# writer"): the duplicate's samples are counted as competing, the echo's source is held and
# faded out while they come and faded in again after, never a step; the flood's ids never
# reach the reader's history (refused_unknown_instances) and every configured source keeps
# rendering. Every check of the whole run applies (streams, force steps, cables in range).
duration_s: 20
envelopes: []           # the echo's source is faded out by the duplicate: no force ranges
faults:
  - {action: process, name: duplicate, at_s: 4.0, for_s: 4.0,
     command: "cdhd-wire-fault --mode duplicate --device-name ${device_name} --source-id 1
               --force 0,0,-2 --rate 1000 --duration 4 --seed 1 --profile ${profile}
               --domain ${domain}"}
  - {action: process, name: flood, at_s: 12.0, for_s: 5.0,
     command: "cdhd-wire-fault --mode flood --device-name ${device_name} --rate 5000
               --duration 5 --seed 2 --profile ${profile} --domain ${domain}"}
budgets:
  max_unplanned_stalls: 2   # as the other plans: this 2-core VM's RT throttling
