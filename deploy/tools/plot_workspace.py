#!/usr/bin/env python3
"""Pictures of workspace boundary meshes written by `cdhd workspace` (paper Fig. 5 style).

  plot_workspace.py --summary summary.json --mesh useful=useful.ply [--mesh label=file.ply ...]
                    --out PREFIX

writes PREFIX_footprint.png (the meshes seen from above on the frame, with the frame points)
and PREFIX_3d.png (3D view). summary.json needs a "geometry" object with frame_min_mm, frame_max_mm,
anchors_mm and centre_mm (as written by `cdhd workspace report` / `volume --png`).
"""
import argparse
import json
import sys

try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import PolyCollection
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection
except ImportError as e:  # pragma: no cover
    sys.exit("plot_workspace.py needs matplotlib (Debian: python3-matplotlib): %s" % e)

COLOURS = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple"]


def read_ply(path):
    with open(path) as f:
        lines = f.read().splitlines()
    nv = nf = 0
    i = 0
    while lines[i] != "end_header":
        w = lines[i].split()
        if w[:2] == ["element", "vertex"]:
            nv = int(w[2])
        if w[:2] == ["element", "face"]:
            nf = int(w[2])
        i += 1
    i += 1
    verts = [tuple(map(float, lines[i + k].split()[:3])) for k in range(nv)]
    faces = [tuple(map(int, lines[i + nv + k].split()[1:4])) for k in range(nf)]
    return verts, faces


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--summary", required=True)
    ap.add_argument("--mesh", action="append", default=[], help="label=file.ply")
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    with open(a.summary) as f:
        geo = json.load(f)["geometry"]
    lo, hi = geo["frame_min_mm"], geo["frame_max_mm"]
    anchors = geo["anchors_mm"]
    centre = geo["centre_mm"]
    meshes = []
    for spec in a.mesh:
        label, _, path = spec.partition("=")
        meshes.append((label, read_ply(path)))

    # Footprint (top view).
    fig, ax = plt.subplots(figsize=(6.5, 6.5))
    ax.plot([lo[0], hi[0], hi[0], lo[0], lo[0]], [lo[1], lo[1], hi[1], hi[1], lo[1]], "k-", lw=1.5, label="frame")
    ax.plot([lo[0], lo[0] + 0.5 * (hi[0] - lo[0])], [lo[1], lo[1]], color="white", lw=3)  # open front (left half)
    for k, (label, (v, faces)) in enumerate(meshes):
        polys = [[(v[i][0], v[i][1]) for i in f] for f in faces]
        c = COLOURS[k % len(COLOURS)]
        ax.add_collection(PolyCollection(polys, facecolors=c, edgecolors="none", alpha=0.35))
        ax.plot([], [], "s", color=c, alpha=0.6, label=label)
    ax.plot([p[0] for p in anchors], [p[1] for p in anchors], "k^", label="frame points Q1..Q8")
    for j, p in enumerate(anchors):
        ax.annotate("Q%d" % (j + 1), (p[0], p[1]), textcoords="offset points", xytext=(4, 4), fontsize=8)
    ax.plot([centre[0]], [centre[1]], "k+", ms=12, label="centre")
    ax.set_xlim(lo[0] - 40, hi[0] + 40)
    ax.set_ylim(lo[1] - 40, hi[1] + 40)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title("%s: workspace footprint" % geo.get("name", ""))
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(a.out + "_footprint.png", dpi=120)
    plt.close(fig)

    # 3D view.
    fig = plt.figure(figsize=(7, 6.5))
    ax = fig.add_subplot(111, projection="3d")
    for k, (label, (v, faces)) in enumerate(meshes):
        tris = [[v[i] for i in f] for f in faces]
        c = COLOURS[k % len(COLOURS)]
        ax.add_collection3d(Poly3DCollection(tris, facecolors=c, edgecolors="k", linewidths=0.1,
                                             alpha=0.25 if len(meshes) > 1 and k == 0 else 0.6))
        ax.plot([], [], "s", color=c, label=label)
    ax.scatter([p[0] for p in anchors], [p[1] for p in anchors], [p[2] for p in anchors], c="k", marker="^")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect((hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]))
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")
    ax.set_title("%s: workspace (3D)" % geo.get("name", ""))
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(a.out + "_3d.png", dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
