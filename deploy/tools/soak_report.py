#!/usr/bin/env python3
"""Per-minute table, stability checks and a PNG of a cdhd-launch soak (deploy/soak.sh).

  soak_report.py REPORT_JSON [--png FILE] [--table FILE] [--rss-growth-mb MB]
                 [--rss-growth-fraction F] [--rate-drop F] [--p99-rise F] [--p99-floor-us US]

From the report's per-second lines (cdhd-launch: every node's RSS from /proc/<pid>/status,
each source's answers per second and round trip p50 / p99 over the second), per minute:
the largest RSS of each process (MB), each source's mean rate (/s), and the median of its
per-second round-trip p50 and p99 (µs). Stable (exit 0) when, after the first minute (start-
up: discovery, allocation of the pools):
  - no process' RSS grows by more than max(rss-growth-mb, rss-growth-fraction of it) from
    the end of the first minute to the end;
  - no source's rate in a later minute falls below (1 - rate-drop) of its second minute;
  - no source's per-minute p99 in the last third exceeds (1 + p99-rise) times the median
    per-minute p99 of the first two thirds plus p99-floor-us (a trend, not a spike of load).
Exit 1 when a check fails, 2 on a bad report (fewer than 2 minutes).
"""
import argparse
import json
import statistics
import sys


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("report")
    ap.add_argument("--png", default="")
    ap.add_argument("--table", default="")
    ap.add_argument("--rss-growth-mb", type=float, default=8.0)
    ap.add_argument("--rss-growth-fraction", type=float, default=0.10)
    ap.add_argument("--rate-drop", type=float, default=0.2)
    ap.add_argument("--p99-rise", type=float, default=1.0)
    ap.add_argument("--p99-floor-us", type=float, default=500.0)
    a = ap.parse_args()

    r = json.load(open(a.report))
    lines = r.get("lines", [])
    minutes = {}
    for ln in lines:
        m = int((ln["t_s"] - 1) // 60)
        minutes.setdefault(m, []).append(ln)
    if len(minutes) < 2:
        print("soak_report: fewer than 2 minutes of lines in %s" % a.report)
        return 2
    nodes = sorted({n for ln in lines for n in ln.get("rss_kb", {})})
    sources = sorted({s for ln in lines for s in ln.get("sources", {})})
    rows = []
    for m in sorted(minutes):
        ls = minutes[m]
        row = {"minute": m + 1, "seconds": len(ls), "rss_mb": {}, "rate": {}, "p50": {}, "p99": {}}
        for n in nodes:
            v = [ln["rss_kb"][n] for ln in ls if n in ln.get("rss_kb", {})]
            row["rss_mb"][n] = max(v) / 1024.0 if v else 0.0
        for s in sources:
            v = [ln["sources"][s] for ln in ls if s in ln.get("sources", {})]
            row["rate"][s] = statistics.mean(x["rate"] for x in v) if v else 0.0
            p50 = [x["rtt_p50_us"] for x in v if x["rtt_p50_us"] > 0]
            p99 = [x["rtt_p99_us"] for x in v if x["rtt_p99_us"] > 0]
            row["p50"][s] = statistics.median(p50) if p50 else 0.0
            row["p99"][s] = statistics.median(p99) if p99 else 0.0
        rows.append(row)

    # The table.
    head = "min  " + " ".join("%9s" % ("rss " + n)[:9] for n in nodes) + " |" + " |".join(
        " %-6s rate p50/p99 us" % s[:6] for s in sources)
    out = [head, "     " + " ".join("%9s" % "MB" for _ in nodes)]
    for row in rows:
        txt = "%3d  " % row["minute"] + " ".join("%9.1f" % row["rss_mb"][n] for n in nodes) + " |"
        txt += " |".join(" %6.0f/s %5.0f/%-5.0f" % (row["rate"][s], row["p50"][s], row["p99"][s])
                         for s in sources)
        out.append(txt)

    # Stability (complete minutes only: the last one may be partial).
    full = [row for row in rows if row["seconds"] >= 50]
    checks = []

    def check(ok, what):
        checks.append((ok, what))

    if len(full) >= 2:
        first, last = full[0], full[-1]
        for n in nodes:
            grow = last["rss_mb"][n] - first["rss_mb"][n]
            bound = max(a.rss_growth_mb, a.rss_growth_fraction * first["rss_mb"][n])
            check(grow <= bound, "%s RSS %.1f -> %.1f MB from minute %d to %d (growth %.1f MB, "
                  "bound %.1f MB)" % (n, first["rss_mb"][n], last["rss_mb"][n], first["minute"],
                                      last["minute"], grow, bound))
        ref = full[1] if len(full) >= 3 else full[0]
        for s in sources:
            lo = min(row["rate"][s] for row in full[1:])
            check(lo >= (1 - a.rate_drop) * ref["rate"][s],
                  "%s rate: lowest minute %.0f/s against %.0f/s in minute %d (bound %.0f %%)" %
                  (s, lo, ref["rate"][s], ref["minute"], 100 * (1 - a.rate_drop)))
            p99s = [row["p99"][s] for row in full]
            cut = max(1, (2 * len(p99s)) // 3)
            base = statistics.median(p99s[:cut])
            tail = max(p99s[cut:]) if p99s[cut:] else p99s[-1]
            bound = (1 + a.p99_rise) * base + a.p99_floor_us
            check(tail <= bound, "%s p99: last third up to %.0f us against %.0f us before "
                  "(bound %.0f us)" % (s, tail, base, bound))
    else:
        check(False, "at least 2 complete minutes")
    out.append("")
    for ok, what in checks:
        out.append(("[ ok ] " if ok else "[FAIL] ") + what)
    stable = all(ok for ok, _ in checks)
    out.append("soak: " + ("stable" if stable else "NOT STABLE"))
    text = "\n".join(out)
    print(text)
    if a.table:
        with open(a.table, "w") as f:
            f.write(text + "\n")
        with open(a.table.rsplit(".", 1)[0] + ".json", "w") as f:
            json.dump({"minutes": rows, "checks": [{"ok": ok, "check": w} for ok, w in checks],
                       "stable": stable}, f, indent=1)

    if a.png:
        try:
            import matplotlib
            matplotlib.use("Agg")
            import matplotlib.pyplot as plt
        except ImportError:
            print("soak_report: matplotlib missing (apt-get install python3-matplotlib): no PNG")
        else:
            t = [ln["t_s"] / 60.0 for ln in lines]
            fig, ax = plt.subplots(3, 1, figsize=(10, 10), sharex=True)
            for n in nodes:
                ax[0].plot(t, [ln.get("rss_kb", {}).get(n, float("nan")) / 1024.0 for ln in lines],
                           label=n)
            ax[0].set_ylabel("RSS [MB]")
            ax[0].legend(loc="upper left", fontsize=8)
            for s in sources:
                ax[1].plot(t, [ln.get("sources", {}).get(s, {}).get("rate", float("nan"))
                               for ln in lines], label=s, lw=0.7)
            ax[1].set_ylabel("answers used [1/s]")
            ax[1].legend(loc="lower left", fontsize=8)
            for s in sources:
                mins = [row["minute"] - 0.5 for row in rows]
                l, = ax[2].plot(mins, [row["p99"][s] for row in rows], "o-", label=s + " p99")
                ax[2].plot(mins, [row["p50"][s] for row in rows], "s--", color=l.get_color(),
                           label=s + " p50")
            ax[2].set_ylabel("round trip [us] (per-minute median)")
            ax[2].set_xlabel("minutes")
            ax[2].legend(loc="upper left", fontsize=8, ncol=2)
            ax[0].set_title("cdhd soak: %s" % ("stable" if stable else "NOT STABLE"))
            fig.tight_layout()
            fig.savefig(a.png, dpi=90)
            print("soak_report: %s" % a.png)
    return 0 if stable else 1


if __name__ == "__main__":
    sys.exit(main())
