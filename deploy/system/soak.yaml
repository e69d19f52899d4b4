# Soak plan (deploy/soak.sh, docs/system.md "Soak"): the whole system without faults for
# the soak's length (deploy/soak.sh sets --duration); the operator session (master.yaml)
# repeats every 21 s. deploy/tools/soak_report.py turns the per-second lines of the report
# into a per-minute table (RSS of every process, rates, round trip p50 / p99 per source),
# the stability checks and a PNG.
duration_s: 600
faults: []
