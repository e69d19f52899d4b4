#!/usr/bin/env python3
"""Pictures of workspace boundary meshes written by `cdhd workspace` (paper Fig. 5 style).

  plot_workspace.py --summary summary.json --mesh useful=useful.ply [--mesh label=file.ply ...]
                    --out PREFIX [--layout-json FILE]

writes
  PREFIX_footprint.png  the meshes seen from above on the frame, the frame points Q1..Q8 and
                        the open front of the frame (the operator's side, y = frame min)
  PREFIX_3d.png         3D: the frame with the translational mesh translucent and the useful
                        mesh opaque inside it, and beside it the useful workspace on its own,
                        zoomed (when it is small against the frame)
Both carry the design name, the criterion and every mesh's volume (mm^3 and cm^3).

summary.json is what `cdhd workspace report` (DIR/summary.json) or `volume --png` (PREFIX.json)
writes: a "geometry" object (name, frame_min_mm, frame_max_mm, anchors_mm, centre_mm) and,
under each mesh label, its volume object (volume_mm3, centre_inside, ranges).
--layout-json writes where the labels ended up (pixel boxes, overlaps left) for tests.
"""
import argparse
import json
import math
import sys

try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.collections import PolyCollection
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    from mpl_toolkits.mplot3d import proj3d
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection
except ImportError as e:  # pragma: no cover
    sys.exit("plot_workspace.py needs matplotlib (Debian: python3-matplotlib): %s" % e)

COLOURS = {"translational": "tab:blue", "useful": "tab:orange"}
OTHER_COLOURS = ["tab:green", "tab:red", "tab:purple", "tab:brown"]
OPEN_FRONT = "tab:red"
DPI = 120
LIGHT = np.array([-0.4, -0.6, 0.7]) / np.linalg.norm([-0.4, -0.6, 0.7])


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
    verts = np.array([list(map(float, lines[i + k].split()[:3])) for k in range(nv)]).reshape(-1, 3)
    faces = np.array([list(map(int, lines[i + nv + k].split()[1:4])) for k in range(nf)], dtype=int).reshape(-1, 3)
    return verts, faces


def colour(label, k):
    return COLOURS.get(label, OTHER_COLOURS[k % len(OTHER_COLOURS)])


def extent(verts):
    if len(verts) == 0:
        return 0.0
    return float(np.max(verts.max(axis=0) - verts.min(axis=0)))


def fmt_si(v):
    """3.1e+04 -> '3.1·10⁴' style without unicode superscripts: '3.10e4'."""
    if v == 0:
        return "0"
    e = int(math.floor(math.log10(abs(v))))
    return "%.2fe%d" % (v / 10 ** e, e)


def describe_ranges(r):
    """'θ ±15°, ρ 20–35°' from a ranges object (theta_lo_deg, theta_hi_deg, rho_deg)."""
    if not r:
        return ""
    lo, hi, rho = r.get("theta_lo_deg"), r.get("theta_hi_deg"), r.get("rho_deg")
    parts = []
    if lo and hi:
        if all(abs(a - b) < 1e-6 for a, b in zip(lo, hi)):
            parts.append("θ = (%s)°" % ", ".join("%g" % round(a, 2) for a in lo))
        elif all(abs(a + b) < 1e-6 for a, b in zip(lo, hi)):
            t = [round(b, 2) for b in hi]
            parts.append("θx,θy ±%g°, θz ±%g°" % (t[0], t[2]) if t[0] == t[1] else
                         "θ ±(%s)°" % ", ".join("%g" % a for a in t))
        else:
            parts.append("θ %s…%s°" % (lo, hi))
    if rho:
        parts.append("ρ %g–%g°" % (round(rho[0], 2), round(rho[1], 2)))
    return ", ".join(parts)


def volume_line(label, vol):
    """'useful (θx,θy ±15°, θz ±15°, ρ 20–35°): 4.89e4 mm³ (48.9 cm³)'."""
    if not vol or "volume_mm3" not in vol:
        return label
    r = describe_ranges(vol.get("ranges"))
    head = "%s (%s)" % (label, r) if r else label
    if not vol.get("centre_inside", True):
        return "%s: 0 mm³ (centre outside)" % head
    v = vol["volume_mm3"]
    cm3 = v / 1000.0
    return "%s: %s mm³ (%s cm³)" % (head, fmt_si(v), "{:,.0f}".format(cm3) if cm3 >= 100 else "%.3g" % cm3)


def shade(c, normals, alpha):
    """Face colours of `c` lit by LIGHT (Lambert, with ambient), alpha per face."""
    base = np.array(matplotlib.colors.to_rgb(c))
    k = 0.4 + 0.6 * np.abs(normals @ LIGHT)
    rgb = np.clip(base[None, :] * k[:, None], 0, 1)
    return np.hstack([rgb, np.full((len(rgb), 1), alpha)])


def face_normals(v, f):
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    length = np.linalg.norm(n, axis=1)
    keep = length > 1e-9
    n[keep] /= length[keep][:, None]
    return n, keep


# ---- labels that do not overlap ------------------------------------------------------------
def place_labels(fig, ax, points_px, texts, outward_from, fontsize=8, avoid_px=()):
    """Labels for points (display pixels) pushed apart until no two boxes overlap and no box
    covers a point; each label is drawn with a leader line to its point. Returns the boxes
    [x0, y0, x1, y1] (pixels) and the number of overlapping pairs left."""
    renderer = fig.canvas.get_renderer()
    sizes = []
    for t in texts:
        a = fig.text(0, 0, t, fontsize=fontsize)
        bb = a.get_window_extent(renderer)
        sizes.append((bb.width + 6, bb.height + 4))
        a.remove()
    pts = np.array(points_px, dtype=float).reshape(-1, 2)
    avoid = np.vstack([pts, np.array(avoid_px, dtype=float).reshape(-1, 2)])
    wh = np.array(sizes)
    box = ax.get_window_extent(renderer)
    lo = np.array([box.x0, box.y0]) + wh / 2
    hi = np.array([box.x1, box.y1]) - wh / 2
    pos = np.empty_like(pts)
    for i, p in enumerate(pts):
        d = p - np.asarray(outward_from, dtype=float)
        d = d / np.linalg.norm(d) if np.linalg.norm(d) > 1e-6 else np.array([0.0, 1.0])
        pos[i] = p + d * (10 + 0.5 * np.abs(d) @ wh[i])
    pos = np.clip(pos, lo, hi)

    def overlaps(i, j):
        o = (wh[i] + wh[j]) / 2 - np.abs(pos[i] - pos[j])
        return o if (o > 0).all() else None

    for _ in range(400):
        moved = False
        for i in range(len(pts)):
            for j in range(i + 1, len(pts)):
                o = overlaps(i, j)
                if o is None:
                    continue
                k = 0 if o[0] < o[1] else 1  # separate along the axis of least overlap
                s = 1.0 if pos[i][k] > pos[j][k] or (pos[i][k] == pos[j][k] and i < j) else -1.0
                pos[i][k] += s * (o[k] / 2 + 0.5)
                pos[j][k] -= s * (o[k] / 2 + 0.5)
                moved = True
            for q in avoid:  # no label over a point (its own or another's)
                o = wh[i] / 2 + 3 - np.abs(pos[i] - q)
                if (o > 0).all():
                    k = 0 if o[0] < o[1] else 1
                    pos[i][k] += (1.0 if pos[i][k] >= q[k] else -1.0) * (o[k] + 0.5)
                    moved = True
        pos = np.clip(pos, lo, hi)
        if not moved:
            break
    left = sum(1 for i in range(len(pts)) for j in range(i + 1, len(pts)) if overlaps(i, j) is not None)
    boxes = []
    for i, (p, t) in enumerate(zip(pts, texts)):
        off = (pos[i] - p) * 72.0 / fig.dpi  # offset points
        ax.annotate(t, xy=(float(p[0]), float(p[1])), xycoords="figure pixels",
                    xytext=tuple(off), textcoords="offset points", fontsize=fontsize, ha="center",
                    va="center", zorder=20,
                    bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="0.6", lw=0.5, alpha=0.9),
                    arrowprops=dict(arrowstyle="-", color="0.35", lw=0.6, shrinkA=0, shrinkB=2))
        boxes.append([float(pos[i][0] - wh[i][0] / 2), float(pos[i][1] - wh[i][1] / 2),
                      float(pos[i][0] + wh[i][0] / 2), float(pos[i][1] + wh[i][1] / 2)])
    return boxes, left


def outside_note(fig, summary, meshes, y):
    """A red line under the title when the centre is outside a mesh's workspace."""
    out = [label for label, _ in meshes if not (summary.get(label) or {}).get("centre_inside", True)]
    if out:
        c = summary["geometry"]["centre_mm"]
        fig.text(0.5, y, "the centre (%g, %g, %g) mm is outside the %s workspace%s: volume 0"
                 % (c[0], c[1], c[2], " and the ".join(out), "s" if len(out) > 1 else ""),
                 ha="center", va="top", fontsize=9, color=OPEN_FRONT)


def all_texts(fig):
    return sorted({t.get_text() for t in fig.findobj(matplotlib.text.Text) if t.get_text()})


# ---- footprint -----------------------------------------------------------------------------
def footprint(summary, geo, meshes, out, layout):
    lo, hi = geo["frame_min_mm"], geo["frame_max_mm"]
    anchors = np.array(geo["anchors_mm"], dtype=float)
    centre = geo["centre_mm"]
    fig = plt.figure(figsize=(7.2, 8.4), dpi=DPI)
    ax = fig.add_axes([0.10, 0.225, 0.86, 0.69])
    x0, x1, y0, y1 = lo[0], hi[0], lo[1], hi[1]
    ax.plot([x0, x0, x1, x1], [y0, y1, y1, y0], "k-", lw=1.8)  # side and back panels
    ax.plot([x0, x1], [y0, y0], ls=(0, (5, 3)), color=OPEN_FRONT, lw=1.8)  # open front
    ax.text(0.5 * (x0 + x1), y0 - 22, "open front: operator side", ha="center", va="top",
            fontsize=8, color=OPEN_FRONT)
    handles = [Line2D([], [], color="k", lw=1.8, label="frame: left, back, right panels"),
               Line2D([], [], color=OPEN_FRONT, ls=(0, (5, 3)), lw=1.8,
                      label="open front (y = %g mm): no panel, the operator reaches in" % y0)]
    for k, (label, (v, faces)) in enumerate(meshes):
        c = colour(label, k)
        if len(faces):
            polys = v[faces][:, :, :2]
            ax.add_collection(PolyCollection(polys, facecolors=c, edgecolors="none",
                                             alpha=0.35 if label == "translational" else 0.8))
        handles.append(Patch(color=c, alpha=0.6, label=volume_line(label, summary.get(label))))
    ax.plot(anchors[:, 0], anchors[:, 1], "k^", ms=7)
    handles.append(Line2D([], [], color="k", marker="^", ls="none", label="frame points Q1..Q8"))
    ax.plot([centre[0]], [centre[1]], "k+", ms=12, mew=1.5)
    handles.append(Line2D([], [], color="k", marker="+", ms=10, ls="none",
                          label="centre (%g, %g, %g) mm" % tuple(centre)))
    pad = 0.2 * max(x1 - x0, y1 - y0)
    ax.set_xlim(x0 - pad, x1 + pad)
    ax.set_ylim(y0 - pad, y1 + pad)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title("%s: workspace seen from above" % geo.get("name", ""))
    outside_note(fig, summary, meshes, 0.985)
    fig.legend(handles=handles, loc="lower left", bbox_to_anchor=(0.04, 0.01), fontsize=8,
               frameon=False)
    crit = summary.get("criterion")
    if crit:
        fig.text(0.96, 0.02, "criterion %s, wrench %s" % (crit, summary.get("wrench_definition", "?")),
                 ha="right", va="bottom", fontsize=7, color="0.3")

    # Frame points that coincide from above (Q1 over Q3, Q7 over Q8) share one label with z.
    fig.canvas.draw()
    px = ax.transData.transform(anchors[:, :2])
    groups = []
    for j in range(len(anchors)):
        for g in groups:
            if np.linalg.norm(px[g[0]] - px[j]) < 6:
                g.append(j)
                break
        else:
            groups.append([j])
    texts, points = [], []
    for g in groups:
        if len(g) == 1:
            texts.append("Q%d" % (g[0] + 1))
        else:
            g = sorted(g, key=lambda j: -anchors[j, 2])
            texts.append("\n".join("Q%d z %+.0f mm" % (j + 1, anchors[j, 2]) for j in g))
        points.append(px[g[0]])
    mid = ax.transData.transform([0.5 * (x0 + x1), 0.5 * (y0 + y1)])
    centre_px = ax.transData.transform([centre[0], centre[1]])
    boxes, left = place_labels(fig, ax, points, texts, mid, avoid_px=[centre_px])
    fig.savefig(out, dpi=DPI)
    layout[out] = {"labels": texts, "boxes_px": boxes, "overlaps": left, "texts": all_texts(fig),
                   "size_px": [int(fig.bbox.width), int(fig.bbox.height)]}
    plt.close(fig)


# ---- 3D ------------------------------------------------------------------------------------
def frame_3d(ax, lo, hi):
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    # Left, back and right panels (faint), their edges; the front (y = y0) is open.
    panels = [[(x0, y0, z0), (x0, y1, z0), (x0, y1, z1), (x0, y0, z1)],
              [(x0, y1, z0), (x1, y1, z0), (x1, y1, z1), (x0, y1, z1)],
              [(x1, y0, z0), (x1, y1, z0), (x1, y1, z1), (x1, y0, z1)]]
    ax.add_collection3d(Poly3DCollection(panels, facecolors=(0.5, 0.5, 0.5, 0.06), edgecolors="none"))
    edges = [((x0, y1, z0), (x1, y1, z0)), ((x0, y1, z1), (x1, y1, z1)),
             ((x0, y0, z0), (x0, y1, z0)), ((x0, y0, z1), (x0, y1, z1)),
             ((x1, y0, z0), (x1, y1, z0)), ((x1, y0, z1), (x1, y1, z1)),
             ((x0, y1, z0), (x0, y1, z1)), ((x1, y1, z0), (x1, y1, z1)),
             ((x0, y0, z0), (x0, y0, z1)), ((x1, y0, z0), (x1, y0, z1))]
    for a, b in edges:
        ax.plot(*zip(a, b), color="k", lw=0.9)
    for a, b in [((x0, y0, z0), (x1, y0, z0)), ((x0, y0, z1), (x1, y0, z1))]:
        ax.plot(*zip(a, b), color=OPEN_FRONT, lw=1.4, ls=(0, (5, 3)))


def clean_panes(ax):
    for a in (ax.xaxis, ax.yaxis, ax.zaxis):
        a.set_pane_color((1, 1, 1, 0))
        try:
            a._axinfo["grid"]["color"] = (0.85, 0.85, 0.85, 1)
        except (AttributeError, KeyError, TypeError):  # private in matplotlib; cosmetic only
            pass


def add_mesh(ax, v, faces, c, alpha, edges):
    if not len(faces):
        return
    n, keep = face_normals(v, faces)
    if not keep.any():
        return
    f = faces[keep]
    ax.add_collection3d(Poly3DCollection(v[f], facecolors=shade(c, n[keep], alpha),
                                         edgecolors=(0, 0, 0, 0.25) if edges else "none",
                                         linewidths=0.15 if edges else 0))


def project(ax, pts3):
    xs, ys, _ = proj3d.proj_transform(pts3[:, 0], pts3[:, 1], pts3[:, 2], ax.get_proj())
    return ax.transData.transform(np.column_stack([xs, ys]))


def view_3d(summary, geo, meshes, out, layout):
    lo, hi = geo["frame_min_mm"], geo["frame_max_mm"]
    anchors = np.array(geo["anchors_mm"], dtype=float)
    centre = np.array(geo["centre_mm"], dtype=float)
    frame_extent = max(h - l for l, h in zip(lo, hi))
    # The zoomed panel: the useful mesh (else the smallest) when it is small against the frame.
    zoom = None
    named = [m for m in meshes if m[0] == "useful"]
    candidates = named or sorted(meshes, key=lambda m: extent(m[1][0]))
    if candidates and extent(candidates[0][1][0]) < 0.3 * frame_extent:
        zoom = candidates[0]
    fig = plt.figure(figsize=(13.0 if zoom else 7.5, 7.4), dpi=DPI)
    ax = fig.add_axes([0.0, 0.12, 0.56 if zoom else 1.0, 0.77], projection="3d")
    clean_panes(ax)
    ax.computed_zorder = False  # draw in order: frame, translucent outer mesh, inner mesh, points
    frame_3d(ax, lo, hi)
    order = sorted(range(len(meshes)), key=lambda k: -extent(meshes[k][1][0]))
    handles = []
    for rank, k in enumerate(order):
        label, (v, faces) = meshes[k]
        c = colour(label, k)
        outer = len(meshes) > 1 and rank < len(meshes) - 1
        add_mesh(ax, v, faces, c, 0.13 if outer else 0.95, edges=not outer)
    for k, (label, _) in enumerate(meshes):
        handles.append(Patch(color=colour(label, k), alpha=0.6, label=volume_line(label, summary.get(label))))
    ax.scatter(anchors[:, 0], anchors[:, 1], anchors[:, 2], c="k", marker="^", s=28, depthshade=False)
    ax.scatter([centre[0]], [centre[1]], [centre[2]], c="k", marker="+", s=80, depthshade=False)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect((hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]))
    ax.view_init(elev=20, azim=-62)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")
    fig.text(0.28 if zoom else 0.5, 0.905,
             "in the frame (translucent: translational; opaque: useful)" if len(meshes) > 1
             else "in the frame", ha="center", va="top", fontsize=10)
    handles += [Line2D([], [], color="k", lw=0.9, label="frame: left, back, right panels"),
                Line2D([], [], color=OPEN_FRONT, ls=(0, (5, 3)), lw=1.4,
                       label="open front (y = %g mm): no panel, the operator reaches in" % lo[1]),
                Line2D([], [], color="k", marker="^", ls="none", label="frame points Q1..Q8"),
                Line2D([], [], color="k", marker="+", ms=10, ls="none",
                       label="centre (%g, %g, %g) mm" % tuple(centre))]
    fig.suptitle("%s: workspace" % geo.get("name", ""), fontsize=13, y=0.985)
    outside_note(fig, summary, meshes, 0.945)
    fig.legend(handles=handles, loc="lower left", bbox_to_anchor=(0.02, 0.0), fontsize=8,
               frameon=False, ncol=2 if zoom else 1)
    crit = summary.get("criterion")
    if crit:
        fig.text(0.98, 0.01, "criterion %s, wrench %s" % (crit, summary.get("wrench_definition", "?")),
                 ha="right", va="bottom", fontsize=7, color="0.3")

    if zoom:
        label, (v, faces) = zoom
        az = fig.add_axes([0.55, 0.12, 0.44, 0.77], projection="3d")
        clean_panes(az)
        vol = summary.get(label) or {}
        k = [m[0] for m in meshes].index(label)
        if extent(v) > 1e-6:
            mn, mx = v.min(axis=0), v.max(axis=0)
            half = 0.6 * float(np.max(mx - mn))
            mid = 0.5 * (mn + mx)
            floor = mid[2] - half
            shadow = v[faces].copy()
            shadow[:, :, 2] = floor  # its footprint on the floor of the box, for depth
            az.add_collection3d(Poly3DCollection(shadow, facecolors=(0.6, 0.6, 0.6, 0.25),
                                                 edgecolors="none"))
            add_mesh(az, v, faces, colour(label, k), 0.95, edges=True)
        else:
            half = 20.0
            mid = centre
            az.text(centre[0], centre[1], centre[2] + 0.3 * half,
                    "centre outside:\nno %s workspace" % label, ha="center", fontsize=10)
        az.scatter([centre[0]], [centre[1]], [centre[2]], c="k", marker="+", s=80, depthshade=False)
        az.set_xlim(mid[0] - half, mid[0] + half)
        az.set_ylim(mid[1] - half, mid[1] + half)
        az.set_zlim(mid[2] - half, mid[2] + half)
        az.set_box_aspect((1, 1, 1))
        az.view_init(elev=20, azim=-62)
        az.set_xlabel("x (mm)")
        az.set_ylabel("y (mm)")
        az.set_zlabel("z (mm)")
        title = "%s workspace alone, zoomed" % label
        if vol.get("volume_mm3"):
            title += ": %s mm³" % fmt_si(vol["volume_mm3"])
        fig.text(0.77, 0.905, title, ha="center", va="top", fontsize=10)

    fig.canvas.draw()
    px = project(ax, anchors)
    cpx = project(ax, centre.reshape(1, 3))
    mid = project(ax, np.array([[0.5 * (l + h) for l, h in zip(lo, hi)]]))[0]
    boxes, left = place_labels(fig, ax, px, ["Q%d" % (j + 1) for j in range(len(anchors))], mid,
                               avoid_px=cpx)
    fig.savefig(out, dpi=DPI)
    layout[out] = {"labels": ["Q%d" % (j + 1) for j in range(len(anchors))], "boxes_px": boxes,
                   "overlaps": left, "zoom": zoom[0] if zoom else None, "texts": all_texts(fig),
                   "size_px": [int(fig.bbox.width), int(fig.bbox.height)]}
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--summary", required=True)
    ap.add_argument("--mesh", action="append", default=[], help="label=file.ply")
    ap.add_argument("--out", required=True)
    ap.add_argument("--layout-json", help="write the label boxes and overlaps left here")
    a = ap.parse_args()
    with open(a.summary) as f:
        summary = json.load(f)
    geo = summary["geometry"]
    meshes = []
    for spec in a.mesh:
        label, _, path = spec.partition("=")
        meshes.append((label, read_ply(path)))
    layout = {}
    footprint(summary, geo, meshes, a.out + "_footprint.png", layout)
    view_3d(summary, geo, meshes, a.out + "_3d.png", layout)
    if a.layout_json:
        with open(a.layout_json, "w") as f:
            json.dump(layout, f, indent=1)


if __name__ == "__main__":
    main()
