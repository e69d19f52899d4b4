"""Checks a cdhd-launch report of a fault plan against the configured hold and fade times.

  fault_report_check.py REPORT_JSON LAUNCH_EXIT_CODE SYSTEM_DIR

The hold / fade times come from SYSTEM_DIR's master.yaml (per source) and mapper.yaml (its
master and robot holds); the remote nodes' default hold is 50 ms. Margins are for a loaded
2-core machine: generous, but a missing fade (resumption at full force), a cut before the
hold time, or a fault nobody detected fails. Exit 0 when every assertion holds.
"""
import json
import sys

import yaml

from report_checks import done, need

LOAD_MARGIN_S = 0.3       # scheduling on a loaded machine: late detection is reported, not felt
FADE_SLACK_S = 0.03       # three status periods: a fade seen through 100 Hz status samples
FADE_MARGIN_S = 0.6       # cycles missed under load stretch a fade (dt is clamped per cycle)
REJOIN_S = 15.0           # process start + discovery of a re-joining participant
NODE_HOLD_DEFAULT_S = 0.05

report = json.load(open(sys.argv[1]))
rc = int(sys.argv[2])
system_dir = sys.argv[3]
master_cfg = yaml.safe_load(open(system_dir + "/master.yaml"))
mapper_cfg = yaml.safe_load(open(system_dir + "/mapper.yaml"))
sources = {s["id"]: s for s in master_cfg["sources"]}
def find_key(cfg, key):
    if isinstance(cfg, dict):
        for k, v in cfg.items():
            if k == key:
                return v
            r = find_key(v, key)
            if r is not None:
                return r
    return None
robot_hold = find_key(mapper_cfg, "robot_hold_s") or NODE_HOLD_DEFAULT_S
master_hold = max(find_key(mapper_cfg, "master_hold_s") or NODE_HOLD_DEFAULT_S,
                  NODE_HOLD_DEFAULT_S)

need(rc == 0, "cdhd-launch exit 0 (every check passed; exit %d)" % rc)
need(report["ok"] == (rc == 0), "the exit code agrees with the report")
for c in report["checks"]:
    if not c["ok"]:
        print("     failed check: %s: %s" % (c["check"], c["detail"]))
for name, n in report["nodes"].items():
    need(n["exit_codes"] and all(c == 0 for c in n["exit_codes"]) and not n["unexpected_exits"],
         "%s: no crash, every run exited 0 on SIGTERM (%s)" % (name, n["exit_codes"]))
    need(all(c == 128 + 9 for c in n["killed_exit_codes"]),
         "%s: the killed runs ended by SIGKILL only (%s)" % (name, n["killed_exit_codes"]))
faults = report["faults"]
need(len(faults) > 0 and all(f["happened"] for f in faults),
     "every planned fault happened (%d)" % len(faults))
for f in faults:
    what = "%s %s at %.1f s for %.1f s" % (f["action"], f["node"], f["at_s"], f["down_s"])
    det = f["detection_s"]
    if f["action"] == "kill":
        need(f["rendered_force_before_n"] >= 0.5,
             "%s: during contact (%.2f N rendered before it)" % (what, f["rendered_force_before_n"]))
    stalled = f.get("loop_stall_in_window", False)
    if stalled:
        print("     %s: a loop stall of the master (not planned) in its window: checked on the "
              "rise, detection not before the hold" % what)
    if f["kind"] == "source":
        cfg = sources[f["source_id"]]
        hold, fade_in = cfg["hold_s"], cfg["fade_in_s"]
        need((stalled or hold - FADE_SLACK_S <= det) and 0 <= det <= hold + LOAD_MARGIN_S,
             "%s: detected %.3f s after it, within [hold_s - %.2f, hold_s + %.1f] (hold_s %.3f)" %
             (what, det, FADE_SLACK_S, LOAD_MARGIN_S, hold))
    elif f["kind"] == "master":
        fade_in = min(s["fade_in_s"] for s in sources.values())
        if f["down_s"] >= 0.5:
            need(0 <= det <= master_hold + LOAD_MARGIN_S,
                 "%s: a remote node reported the master lost %.3f s after it (%s; bound %.2f s)" %
                 (what, det, f["detected_by"], master_hold + LOAD_MARGIN_S))
        else:
            print("     %s: detected %.3f s (%s)" % (what, det, f["detected_by"]))
    else:
        fade_in = None
        need(0 <= det <= robot_hold + LOAD_MARGIN_S,
             "%s: its peer reported it lost %.3f s after it (%s; bound %.2f s)" %
             (what, det, f["detected_by"], robot_hold + LOAD_MARGIN_S))
    need(f["back"] and 0 <= f["pickup_s"] <= REJOIN_S,
         "%s: picked up %.3f s after the %s" %
         (what, f["pickup_s"], "SIGCONT" if f["action"] == "stop" else "restart"))
    if fade_in is not None:
        fades = {k: v for k, v in f["fade_in_s"].items() if v != 0.0}
        need(len(fades) > 0, "%s: the source(s) faded in again (%s)" % (what, f["fade_in_s"]))
        for name, v in fades.items():
            need(fade_in - FADE_SLACK_S <= v <= fade_in + FADE_MARGIN_S,
                 "%s: %s faded in over %.3f s (fade_in_s %.2f): no resumption at full force" %
                 (what, name, v, fade_in))
    if f["kind"] == "master" or stalled:  # a stall drops it to pretension: the rise counts
        need(f["largest_status_rise_n"] <= f["step_budget_n"],
             "%s: largest rendered rise %.2f N per status period (budget %.2f N; the stall's "
             "drop %.2f N)" % (what, f["largest_status_rise_n"], f["step_budget_n"],
                               f["largest_status_step_n"]))
    else:
        need(f["largest_status_step_n"] <= f["step_budget_n"],
             "%s: largest rendered change %.2f N per status period (budget %.2f N)" %
             (what, f["largest_status_step_n"], f["step_budget_n"]))
    lo, hi = f["tension_range_n"]
    x = report["tensions"]
    need(lo >= x["t_min_n"] - 1e-6 and hi <= x["t_max_n"] + 1e-6,
         "%s: cables in [%.2f, %.2f] N within [t_min %.2f, t_max %.2f]" %
         (what, lo, hi, x["t_min_n"], x["t_max_n"]))
done()
