#!/usr/bin/env python3
"""Picture of a `cdhd-bench` run: latency over time per path and the latency histograms.

  plot_bench.py --dir OUT [--out OUT/bench.png]

OUT is the bench's --out directory: summary.json names the paths, <path>_samples.csv holds
every received pose (seq, t_s, latency_us) and <path>.csv the per-second figures. Top: every
sample (dots) with the per-second p50 and p99 (lines) on a log scale, and ddsperf's round-trip
p50 / p99 (dashed) when the run measured it; bottom: histogram of each path's latencies.
"""
import argparse
import csv
import json
import math
import os
import sys

try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError as e:  # pragma: no cover
    sys.exit("plot_bench.py needs matplotlib (Debian: python3-matplotlib): %s" % e)

COLOURS = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple"]


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dir", required=True, help="the bench's --out directory")
    ap.add_argument("--out", help="PNG file (default: DIR/bench.png)")
    a = ap.parse_args()
    out = a.out or os.path.join(a.dir, "bench.png")
    with open(os.path.join(a.dir, "summary.json")) as f:
        summary = json.load(f)
    paths = summary["paths"]
    if not paths:
        sys.exit("plot_bench.py: no paths in summary.json")

    fig, (ax_t, ax_h) = plt.subplots(2, 1, figsize=(11, 8))
    every = []
    for i, p in enumerate(paths):
        if "error" in p:  # the path failed: nothing measured
            continue
        colour = COLOURS[i % len(COLOURS)]
        samples = read_csv(os.path.join(a.dir, p["samples_csv"]))
        t = [float(r["t_s"]) for r in samples]
        lat = [float(r["latency_us"]) for r in samples]
        every.extend(x for x in lat if x > 0)
        ax_t.scatter(t, lat, s=1, color=colour, alpha=0.25, linewidths=0)
        secs = [r for r in read_csv(os.path.join(a.dir, p["csv"])) if r["p50_us"] != ""]
        mid = [float(r["t_s"]) + 0.5 for r in secs]
        ax_t.plot(mid, [float(r["p50_us"]) for r in secs], color=colour, lw=1.5,
                  label="%s p50 (%s)" % (p["name"], p["path"]))
        ax_t.plot(mid, [float(r["p99_us"]) for r in secs], color=colour, lw=1.0, ls=":",
                  label="%s p99" % p["name"])
        if lat:
            ax_h.hist(lat, bins=_log_bins(lat), histtype="step", color=colour, lw=1.5,
                      label="%s: p50 %.0f, p99 %.0f, p99.9 %.0f µs, lost %d / %d" % (
                          p["name"], p["latency_us"]["p50"], p["latency_us"]["p99"],
                          p["latency_us"]["p99_9"], p["lost"], p["sent"]))
    floor = summary.get("ddsperf") or {}
    if floor.get("ok"):
        rt = floor["round_trip_us"]
        for ax in (ax_t,):
            ax.axhline(rt["p50"], color="k", ls="--", lw=1, label="ddsperf p50 %.0f µs" % rt["p50"])
            ax.axhline(rt["p99"], color="grey", ls="--", lw=1, label="ddsperf p99 %.0f µs" % rt["p99"])
    s = summary["settings"]
    ax_t.set_yscale("log")
    ax_t.set_xlabel("time since the first measured pose [s]")
    ax_t.set_ylabel("round trip [µs]")
    ax_t.set_title("cdhd-bench %s: %.0f Hz, %s, %s; load %s" % (
        summary.get("version", ""), s["rate_hz"], s["profile"], s["stream_qos"],
        summary["load"].get("loadavg_before", "").split(" ")[0]))
    ax_t.legend(fontsize=7, loc="upper right")
    ax_t.grid(True, which="both", alpha=0.3)
    ax_h.set_xscale("log")
    ax_h.set_yscale("log")
    ax_h.set_xlabel("round trip [µs]")
    ax_h.set_ylabel("poses")
    ax_h.legend(fontsize=7)
    ax_h.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print("wrote %s" % out)


def _log_bins(values, per_decade=20):
    lo = max(min(values), 1.0)
    hi = max(max(values), lo * 1.01)
    n = max(1, int(math.ceil(per_decade * math.log10(hi / lo))))
    return [lo * (hi / lo) ** (k / n) for k in range(n + 1)]


if __name__ == "__main__":
    main()
