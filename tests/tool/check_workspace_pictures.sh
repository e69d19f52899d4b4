#!/usr/bin/env bash
# Workspace pictures (deploy/tools/plot_workspace.py, run by `cdhd workspace report` and
# `volume --png`): both PNGs are written, the useful workspace is visible in both (its colour
# covers pixels; none when the centre is outside), the frame-point labels do not overlap, and the
# design name, the volumes and the open front are on the figures. Skipped (77) without
# matplotlib for /usr/bin/python3 (deploy/setup.sh installs python3-matplotlib).
. "$(dirname "$0")/no_leftovers.sh"  # fails the test if it leaves anything behind
set -euo pipefail
cdhd="$1"
py=/usr/bin/python3
here="$(cd "$(dirname "$0")" && pwd)"
configs="$here/../../deploy/configs"
script="$here/../../deploy/tools/plot_workspace.py"
if ! "$py" -c 'import matplotlib' 2>/dev/null; then
  echo "skipped: $py has no matplotlib (apt-get install python3-matplotlib)"
  exit 77
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# One design with a useful workspace: meshes from the tool, pictures by the script (with the
# label layout written out for the checks).
"$cdhd" workspace report -c "$configs/best_design.yaml" -o "$tmp/best" --no-pictures -n 4 -t 2 \
  >/dev/null
"$py" "$script" --summary "$tmp/best/summary.json" --mesh "translational=$tmp/best/translational.ply" \
  --mesh "useful=$tmp/best/useful.ply" --out "$tmp/best/workspace" --layout-json "$tmp/best/layout.json"

# A centre outside, through the tool: exit 1 as without pictures, and the pictures still drawn.
rc=0
"$cdhd" workspace volume -c "$configs/table1.yaml" -n 4 -t 2 --png "$tmp/t1" >"$tmp/t1.out" 2>"$tmp/t1.err" || rc=$?
[ "$rc" -eq 1 ] || { echo "volume --png (centre outside): exit $rc, want 1" >&2; cat "$tmp/t1.err" >&2; exit 1; }

cat >"$tmp/check.py" <<'PY'
import json, math, struct, sys
import matplotlib.image as mpimg
import numpy as np
best, t1 = sys.argv[1], sys.argv[2]
fail = []
def need(ok, what):
    if not ok:
        fail.append(what)

def png(path):
    with open(path, "rb") as f:
        head = f.read(24)
    need(head[:8] == b"\x89PNG\r\n\x1a\n", path + ": not a PNG")
    w, h = struct.unpack(">II", head[16:24])
    need(w >= 600 and h >= 600, "%s: %dx%d px" % (path, w, h))
    return mpimg.imread(path)

def useful_pixels(img, x0=0.0, x1=1.0):
    """Pixels of the useful workspace's colour (tab:orange, lit or over blue: red high, green
    between, blue low) in the plots, above the legend (the bottom fifth of the figure)."""
    img = img[: int(0.78 * img.shape[0]), int(x0 * img.shape[1]): int(x1 * img.shape[1])]
    r, g, b = img[:, :, 0], img[:, :, 1], img[:, :, 2]
    return int(np.count_nonzero((r > 0.55) & (g > 0.2) & (g < 0.62) & (b < 0.3) & (r - b > 0.4) & (g - b > 0.15)))

summary = json.load(open(best + "/summary.json"))
layout = json.load(open(best + "/layout.json"))
v = summary["useful"]["volume_mm3"]
need(summary["useful"]["centre_inside"] and v > 0, "best_design: no useful volume")
e = int(math.floor(math.log10(v)))
mantissa = "%.2f" % (v / 10 ** e)
for name in ("footprint", "3d"):
    path = best + "/workspace_%s.png" % name
    img = png(path)
    # The footprint; the 3D frame view (left) and the zoomed useful workspace (right).
    for x0, x1, least in ([(0.0, 1.0, 300)] if name == "footprint" else
                          [(0.0, 0.55, 100), (0.55, 1.0, 2000)]):
        n = useful_pixels(img, x0, x1)
        need(n > least, "%s (%.2f-%.2f of the width): the useful workspace covers %d px"
             % (path, x0, x1, n))
    lay = layout[path]
    texts = " | ".join(lay["texts"])
    need(summary["geometry"]["name"] in texts, path + ": no design name")
    need("open front" in texts, path + ": open front not explained")
    need(any(t.startswith("useful") and mantissa in t and "mm³" in t for t in lay["texts"]),
         "%s: useful volume %s not on the figure (%s)" % (path, mantissa, texts))
    need(any(t.startswith("translational") and "mm³" in t for t in lay["texts"]),
         path + ": translational volume not on the figure")
    labels = " ".join(lay["labels"])
    need(all(("Q%d" % k) in labels.split() or ("Q%d " % k) in labels for k in range(1, 9)),
         path + ": labels " + labels)
    boxes = lay["boxes_px"]
    W, H = lay["size_px"]
    for i, a in enumerate(boxes):
        need(0 <= a[0] < a[2] <= W and 0 <= a[1] < a[3] <= H, "%s: label %d off the figure" % (path, i))
        for j in range(i + 1, len(boxes)):
            b = boxes[j]
            apart = a[2] <= b[0] or b[2] <= a[0] or a[3] <= b[1] or b[3] <= a[1]
            need(apart, "%s: labels %s and %s overlap" % (path, lay["labels"][i], lay["labels"][j]))
need(layout[best + "/workspace_3d.png"]["zoom"] == "useful", "3d: no zoomed useful view")

for name in ("footprint", "3d"):
    path = t1 + "_%s.png" % name
    n = useful_pixels(png(path))
    need(n < 50, "%s: centre outside, yet %d px of useful colour" % (path, n))
s = json.load(open(t1 + ".json"))
need(not s["useful"]["centre_inside"] and s["useful"]["volume_mm3"] == 0, "table1 summary")
if fail:
    sys.exit("\n".join(fail))
PY
"$py" "$tmp/check.py" "$tmp/best" "$tmp/t1"
echo "workspace pictures: ok"
