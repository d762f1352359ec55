#!/usr/bin/python3
"""Charts of bvhlab results: `bvhlab plot FILE... --out DIR`.

Inputs, one or more files, charted together:
  bvhlab.results/1 (`bvhlab run`, `bvhlab merge`: DIR/results.json),
  bvhlab.result/1 (one result of `bvhlab build --json` or `bvhlab eval --json`),
  bvhlab.advice/1 (`bvhlab advise --json`: its own chart, below),
  heatmaps of `bvhlab eval --heatmap DIR`: DIR itself, its .npy files or their .json
     sidecars (bvhlab.heatmap/1); grouped by scene, resolution and camera, one
     figure set per group,
  a `bvhlab run` directory: its results.json, and its heatmaps/ where it has them.
A missing file, or one that is none of these: one line on stderr, exit 2, nothing
written.

Charts, each drawn only where the results hold its data (PNG and SVG):
  speed_vs_quality_<scene>: build time (log x, min-max error bars) against SAH and,
     per ray set traced, measured node + triangle tests per ray; one point per
     pipeline, Embree's builders as red squares, the Pareto front dashed, Embree's
     native scene builds as vertical lines;
  sweep_<param>_<scene>: per parameter that a sweep varied (a parameter with several
     values among results that otherwise share their pipeline stages): SAH, build time
     (min-max error bars) and per ray set Mrays/s (single thread, min-max error bars)
     against that parameter, the scene's other pipelines as horizontal references;
  scaling: build time and Mtris/s against triangle count for a scene at several sizes
     (the same mesh at @subdiv=K, or a proc: scene at several n), and build time
     against threads for a pipeline run at 2+ thread counts on one scene;
  refit: over an animation's frames, SAH of each refitted tree / SAH of the same
     pipeline without its refit stage rebuilt on the frame, and the time it saves;
  metric_vs_measurement: per ray set, SAH (and EPO) against measured single-thread
     time per ray, R^2 and Kendall tau per scene (also in metric_summary.json);
  lod_tradeoff_<scene>: for @lod=R scenes, the error (Hausdorff / bbox diagonal, and
     the primary hits that differ) against build time and trace time per ray;
  layout_width_<scene>_<set>: where the results hold several layout widths
     (bvh2/bvh4/bvh8), per ray set, nodes entered, box tests and triangle tests per
     ray and Mrays/s (single thread) against the width, one line per (pipeline,
     collapse), Embree's native BVH as a reference; the other charts take one result
     per build (its bvh2 one where there is one), as the layout changes no build;
  advice_<scene> (advice files): predicted total time (build + N x per-ray) against
     the ray count N per pipeline, the asked N and the crossovers marked;
  heatmaps_<group>_<quantity>[_log] (heatmaps): per group and quantity (node_tests,
     tri_tests, total_tests), every tree's heatmap side by side on one turbo colour
     scale (--log: logarithmic, 0 grey), one colour bar; <group> is the scene, with
     _<width>x<height>_<camera> where one call holds that scene at several;
  heatmap_diff_<group>_<quantity>_<A>_minus_<B> (--diff A,B): A - B per pixel, a
     diverging map white at 0 on a range symmetric about it (red: A costs more), in
     each group holding both A and B (refused where none does); the range is +- the
     largest |A - B|, or with --diff-range P its P-th percentile (pixels beyond drawn
     in the end colours).
--single (what eval --heatmap runs) draws each heatmap alone as the PNG its sidecar
names, and nothing else.
Every chart skipped is printed with the reason. charts.json (bvhlab.charts/1) lists
each chart written with its panels: title, axis labels, scales, limits, ticks, the
series and which carry error bars, and the point labels with their boxes in pixels.
Build times: embree_* builders count their rtcBuildBVH call alone (build.embree_call_ms).
Uses only Debian's matplotlib (python3-matplotlib).
"""
import argparse
import json
import math
import os
import re
import sys


def fail(msg):
    print(f"bvhlab plot: error: {msg}", file=sys.stderr)
    sys.exit(2)


def import_matplotlib():
    """Imported once the inputs are checked: a bad input is refused without the second
    that matplotlib takes to load."""
    global matplotlib, plt, colors, LineCollection, Annotation, Text, FuncFormatter, LogLocator, NullFormatter
    try:
        import matplotlib
        matplotlib.use("Agg")
        matplotlib.rcParams["axes.formatter.useoffset"] = False  # ticks as the values, not "+4.08e1"
        import matplotlib.pyplot as plt
        from matplotlib import colors
        from matplotlib.collections import LineCollection
        from matplotlib.text import Annotation, Text
        from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter
    except ImportError:
        fail("matplotlib is not installed for /usr/bin/python3 (apt-get install python3-matplotlib)")


def import_numpy():
    global np
    try:
        import numpy as np
    except ImportError:
        fail("numpy is not installed for /usr/bin/python3 (apt-get install python3-numpy)")

RAY_ORDER = ["primary", "diffuse", "shadow", "ao", "random"]
DPI = 110
EMBREE_NOTE = "embree_*: the rtcBuildBVH call alone"
TIME_LABEL = f"build time, median (ms; {EMBREE_NOTE})"
TIME_AXIS = "build time, median (ms)"  # beside EMBREE_NOTE in the title
EMBREE_STYLE = dict(marker="s", color="tab:red")
OURS_STYLE = dict(marker="o", color="tab:blue")


# ---------------------------------------------------------------- inputs

def read_json(path):
    try:
        with open(path) as f:
            return json.load(f)
    except OSError as e:
        fail(f"{path}: {e.strerror}")
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        fail(f"{path}: not valid JSON ({e})")


def check_result(path, r, where):
    if not isinstance(r, dict) or not isinstance(r.get("scene"), dict) or "name" not in r["scene"] \
            or "pipeline" not in r:
        fail(f"{path}: {where} is not a bvhlab result (no scene.name or pipeline)")
    return r


def load_inputs(paths):
    """The results of every results and result file, in the order given, the advice files
    and the heatmaps (directories, .npy files and their .json sidecars)."""
    results, advice, heatmaps = [], [], []
    for path in paths:
        if os.path.isdir(path):
            # A `bvhlab run` directory: its results, and its heatmaps where it has them.
            run_results, run_heatmaps = os.path.join(path, "results.json"), os.path.join(path, "heatmaps")
            if os.path.isfile(run_results):
                r, a, _ = load_inputs([run_results])
                results, advice = results + r, advice + a
                if os.path.isdir(run_heatmaps):
                    heatmaps += heatmaps_in_dir(run_heatmaps, allow_empty=True)
            else:
                heatmaps += heatmaps_in_dir(path)
            continue
        if path.endswith(".npy"):
            heatmaps.append(load_heatmap(path[:-len(".npy")] + ".json"))
            continue
        data = read_json(path)
        schema = data.get("schema") if isinstance(data, dict) else None
        if schema == "bvhlab.results/1":
            rs = data.get("results")
            if not isinstance(rs, list) or not rs:
                fail(f"{path}: holds no results")
            results += [check_result(path, r, f"results[{i}]") for i, r in enumerate(rs)]
        elif schema == "bvhlab.result/1":
            results.append(check_result(path, data, "the result"))
        elif schema == "bvhlab.advice/1":
            advice.append(data)
        elif schema == HEATMAP_SCHEMA:
            heatmaps.append(load_heatmap(path, data))
        else:
            fail(f"{path}: not a bvhlab.results/1, bvhlab.result/1, bvhlab.advice/1 or {HEATMAP_SCHEMA} file")
    return results, advice, heatmaps


def machine_of(tool, default):
    if not tool:
        return default
    return f"{tool.get('cpu', default)}, {tool.get('compiler', '')} {tool.get('flags', '')}".strip()


# ---------------------------------------------------------------- what a result holds

def measured(r):
    """A result with a timed build (not a failed configuration, not a tree file read by eval)."""
    b = r.get("build") or {}
    return not r.get("error") and "time_ms" in b and b.get("runs", 1) > 0


def is_embree(r):
    """An embree_* builder: its result times the rtcBuildBVH call (build.embree_call_ms).
    Results written before that field existed are told by the builder's name."""
    b = r.get("build") or {}
    if "embree_call_ms" in b:
        return True
    if REGISTRY["reference"] is not None:
        return builder_of(r) in REGISTRY["reference"]
    return builder_of(r).startswith("embree")


def builder_of(r):
    return (r.get("config") or {}).get("builder") or r["pipeline"].split("+")[0].split(":")[0]


def cost_range(r):
    """What a builder costs, {median, min, max} ms: an embree_* stage's rtcBuildBVH call
    alone (a user of Embree traces Embree's own nodes; the conversion to bvhlab's format
    is ours), else the whole build."""
    b = r["build"]
    return b.get("embree_call_ms") or b["time_ms"]


def cost_ms(r):
    return cost_range(r)["median"]


def spread(stats):
    """(below, above): the error bar lengths of a {median, min, max} timing."""
    m = stats["median"]
    return max(0.0, m - stats.get("min", m)), max(0.0, stats.get("max", m) - m)


def is_animation(r):
    """Frames of an animation experiment: charted by chart_refit, not per frame."""
    if (r.get("experiment") or {}).get("refit_to") or r.get("refit"):
        return True
    name = r["scene"]["name"]
    return "@twist=" in name or "@wave=" in name


def passes_of(r):
    return (r.get("config") or {}).get("passes") or []


def stage_ms(r, stage):
    for s in r["build"].get("stages", []):
        if s["stage"] == stage:
            return s["time_ms"]["median"]
    return None


def ray_stats(r, set_name):
    s = (r.get("rays") or {}).get(set_name)
    return s if s and s.get("count", 0) > 0 else None


def ray_sets(rs):
    """The ray sets traced in any of rs, in RAY_ORDER then by name."""
    names = {k for r in rs for k in (r.get("rays") or {}) if ray_stats(r, k)}
    return [n for n in RAY_ORDER if n in names] + sorted(names - set(RAY_ORDER))


def tests_per_ray(r, set_name):
    s = ray_stats(r, set_name)
    return s["node_tests"]["mean"] + s["tri_tests"]["mean"] if s else None


def mrays(r, set_name):
    s = ray_stats(r, set_name)
    return s.get("mrays_per_s") if s else None


def mrays_spread(r, set_name):
    """Error bars of a single-thread Mrays/s from time_ms_single {median, min, max}: the
    same rays in the slowest and the fastest run."""
    s = ray_stats(r, set_name)
    t = s.get("time_ms_single") if s else None
    m = s.get("mrays_per_s") if s else None
    if not t or not m or not t.get("min") or not t.get("max") or not t.get("median"):
        return 0.0, 0.0
    return max(0.0, m - m * t["median"] / t["max"]), max(0.0, m * t["median"] / t["min"] - m)


def threads_text(*counts):
    return ", ".join(map(str, counts)) + (" thread" if counts == (1,) else " threads")


def safe(s):
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in s)


def group_by(items, key):
    groups = {}
    for it in items:
        groups.setdefault(key(it), []).append(it)
    return groups


def pareto(points):
    """Lower-left front: no other point is both faster and better."""
    front, best = [], math.inf
    for x, y in sorted(points):
        if y < best:
            front.append((x, y))
            best = y
    return front


# ---------------------------------------------------------------- output

class Output:
    """Where the charts go: the files written, what each chart shows (charts.json) and
    the charts skipped with why."""

    def __init__(self, out, machine):
        self.out, self.machine = out, machine
        self.written, self.skipped, self.charts = [], [], []

    def save(self, fig, name, colour_scale=None):
        """colour_scale: for image charts, the colour map and range, in charts.json."""
        fig.canvas.draw()
        panels = [describe_axes(ax) for ax in fig.axes if ax.get_visible() and ax.has_data()]
        for ext in ("png", "svg"):
            path = os.path.join(self.out, f"{name}.{ext}")
            save_figure(fig, path, ext)
            self.written.append(path)
        plt.close(fig)
        chart = {"name": name, "panels": panels}
        if colour_scale:
            chart["colour_scale"] = colour_scale
        self.charts.append(chart)

    def skip(self, why):
        self.skipped.append(why)

    def side_file(self, name, obj):
        path = os.path.join(self.out, name)
        with open(temp_name(path), "w") as f:
            json.dump(obj, f, indent=2)
        os.replace(temp_name(path), path)
        self.written.append(path)

    def finish(self):
        self.side_file("charts.json", {"schema": "bvhlab.charts/1", "charts": self.charts, "skipped": self.skipped})
        for w in self.written:
            print(w)
        for s in self.skipped:
            print(f"skipped {s}")


def temp_name(path):
    return f"{path}.tmp.{os.getpid()}"


def save_figure(fig, path, ext):
    """Written under a temporary name and renamed, so a chart is whole or absent."""
    fig.savefig(temp_name(path), format=ext, dpi=DPI, bbox_inches="tight")
    os.replace(temp_name(path), path)


def box(bb):
    return [round(bb.x0, 1), round(bb.y0, 1), round(bb.x1, 1), round(bb.y1, 1)]


def visible_ticks(ticks, lim):
    lo, hi = min(lim), max(lim)
    return [float(t) for t in ticks if lo <= t <= hi]


def describe_axes(ax):
    """What a reader sees on one panel, for charts.json."""
    renderer = ax.figure.canvas.get_renderer()
    labels = [h for h in ax.get_legend_handles_labels()[1] if not h.startswith("_")]
    bars = [{"label": c.get_label(), "x": bool(c.has_xerr), "y": bool(c.has_yerr)}
            for c in ax.containers if hasattr(c, "has_xerr") and not c.get_label().startswith("_")]
    points = [{"text": t.get_text(), "bbox": box(Text.get_window_extent(t, renderer))}
              for t in ax.texts if isinstance(t, Annotation) and t.get_gid() == "point_label"]
    return {"title": ax.get_title(), "xlabel": ax.get_xlabel(), "ylabel": ax.get_ylabel(),
            "xscale": ax.get_xscale(), "yscale": ax.get_yscale(),
            "xlim": [float(v) for v in ax.get_xlim()], "ylim": [float(v) for v in ax.get_ylim()],
            "xticks": visible_ticks(ax.get_xticks(), ax.get_xlim()),
            "yticks": visible_ticks(ax.get_yticks(), ax.get_ylim()),
            "series": labels, "errorbars": bars, "point_labels": points,
            "bbox": box(ax.get_window_extent(renderer))}


def panel_grid(n, width=6.4, height=4.8, ncols_max=3):
    ncols = n if n <= ncols_max else 2 if n == 4 else ncols_max
    nrows = (n + ncols - 1) // ncols
    fig, axes = plt.subplots(nrows, ncols, figsize=(width * ncols, height * nrows), squeeze=False, dpi=DPI)
    flat = [ax for row in axes for ax in row]
    for ax in flat[n:]:
        ax.set_visible(False)
    return fig, flat[:n]


def figure_legend(fig, handles, labels, ncol, fontsize=8, handlelength=2.0):
    """A legend below the panels, returning the height (inches) it takes."""
    if not labels:
        return 0.0
    fig.legend(handles, labels, loc="lower center", bbox_to_anchor=(0.5, 0.0), ncol=ncol, fontsize=fontsize,
               frameon=False, handlelength=handlelength)
    return 0.15 + 0.19 * ((len(labels) + ncol - 1) // ncol)


def finish_layout(fig, title, legend_axes=None, legend_cols=4, key=None):
    """Suptitle on top, below the panels one legend for the whole figure (so it covers
    no data) and the key of numbered points, then the layout fixed: point labels are
    placed after this. Called again, it replaces the legends."""
    for leg in list(fig.legends):
        leg.remove()
    fig.suptitle(title, fontsize=10)
    handles, labels = {}, []
    for ax in legend_axes or []:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in handles and not lab.startswith("_"):
                handles[lab] = h
                labels.append(lab)
    inches = figure_legend(fig, [handles[l] for l in labels], labels, legend_cols)
    if key:
        ncol = max(1, int(fig.get_figwidth() * 14 / (max(map(len, key)) + 4)))
        height = figure_legend(fig, [plt.Line2D([], [], ls="none")] * len(key), key, ncol, fontsize=7, handlelength=0)
        fig.legends[-1].set_bbox_to_anchor((0.5, inches / fig.get_figheight()), transform=fig.transFigure)
        inches += height
    fig.tight_layout(rect=[0, min(0.45, inches / fig.get_figheight()), 1, 1])  # it leaves room for the suptitle


# ---------------------------------------------------------------- point labels

DIRECTIONS = [(1, 1), (1, -1), (-1, 1), (-1, -1), (1, 0), (-1, 0), (0, 1), (0, -1)]
RADII = [5, 12, 22, 34, 48]  # points
CLEAR = 1.0  # pixels² of overlap (or outside the axes) below which a place is clear


def overlap(a, b):
    w = min(a[2], b[2]) - max(a[0], b[0])
    h = min(a[3], b[3]) - max(a[1], b[1])
    return w * h if w > 0 and h > 0 else 0.0


def outside(b, frame):
    return (b[2] - b[0]) * (b[3] - b[1]) - overlap(b, frame)


def line_boxes(ax, step=5.0, half=2.0):
    """Small display boxes along the data lines of ax (error bars, the Pareto front),
    which a label should rather not cover; the full-height reference lines are left out."""
    polylines = [l.get_xydata() for l in ax.lines if l.get_transform() == ax.transData]
    for c in ax.collections:
        if isinstance(c, LineCollection):
            polylines += c.get_segments()
    boxes = []
    for line in polylines:
        pts = ax.transData.transform(line)
        for (x0, y0), (x1, y1) in zip(pts[:-1], pts[1:]):
            n = max(1, int(math.hypot(x1 - x0, y1 - y0) / step))
            for k in range(n + 1):
                x, y = x0 + (x1 - x0) * k / n, y0 + (y1 - y0) * k / n
                boxes.append([x - half, y - half, x + half, y + half])
    return boxes


def ring(radius):
    """The offsets (points) tried at one distance from a point, with the alignment that
    keeps the text on that side: [(offset, ha, va)]."""
    out = []
    for dx, dy in DIRECTIONS:
        k = 0.75 if dx and dy else 1.0
        out.append(((dx * radius * k, dy * radius * k), "left" if dx > 0 else "right" if dx < 0 else "center",
                    "bottom" if dy > 0 else "top" if dy < 0 else "center"))
    return out


def best_place(probe, renderer, hard, soft, frame):
    """The place for one label (probe, at its point) as (score, offset, ha, va, box,
    radius); score[0] is True where no place was clear of hard boxes and the frame."""
    best = None
    for radius in RADII:
        for off, ha, va in ring(radius):
            probe.xyann = off
            probe.set_ha(ha)
            probe.set_va(va)
            probe.update_positions(renderer)
            b = box(Text.get_window_extent(probe, renderer))
            bad = sum(overlap(b, h) for h in hard) + 8 * outside(b, frame)
            score = (bad >= CLEAR, bad, sum(overlap(b, s) for s in soft) + 2 * radius)
            if best is None or score < best[0]:
                best = (score, off, ha, va, b, radius)
        if not best[0][0] and best[0][2] <= 2 * radius:  # clear, and on no line
            break
    return best


def plan_labels(ax, items, fontsize=7, force=False):
    """Where each label of items [(x, y, text)] goes: it tries offsets around its point,
    nearest first. A place is clear when its box stays inside the axes and off every
    marker and the labels placed so far; among clear places the one covering least of
    the lines (error bars, front) and nearest wins. Returns [(x, y, text, offset, ha,
    va, radius)]; None when some label found no clear place, unless force (then the
    least bad place)."""
    fig = ax.figure
    fig.canvas.draw()  # the limits (autoscaled lazily) and the layout, fixed from here on
    ax.set_xlim(ax.get_xlim())
    ax.set_ylim(ax.get_ylim())
    renderer = fig.canvas.get_renderer()
    pad = 4 * fig.dpi / 72.0  # a marker's half-width, in pixels
    centres = [ax.transData.transform((x, y)) for x, y, _ in items]
    hard = [[cx - pad, cy - pad, cx + pad, cy + pad] for cx, cy in centres]
    soft, frame, plan = line_boxes(ax), box(ax.get_window_extent(renderer)), []
    probe = ax.annotate("", (0, 0), textcoords="offset points", xytext=(0, 0), fontsize=fontsize)
    for i in sorted(range(len(items)), key=lambda i: tuple(centres[i])):
        x, y, text = items[i]
        probe.xy = (x, y)
        probe.set_text(text)
        (not_clear, _, _), off, ha, va, b, radius = best_place(probe, renderer, hard, soft, frame)
        if not_clear and not force:
            plan = None
            break
        hard.append(b)
        plan.append((x, y, text, off, ha, va, radius))
    probe.remove()
    return plan


def draw_labels(ax, plan, fontsize=7):
    """Draws a plan of plan_labels; labels away from their point get a thin leader line."""
    for x, y, text, off, ha, va, radius in plan:
        arrow = dict(arrowstyle="-", color="0.55", lw=0.5, shrinkA=0, shrinkB=2) if radius > RADII[0] else None
        t = ax.annotate(text, (x, y), textcoords="offset points", xytext=off, ha=ha, va=va, fontsize=fontsize,
                        arrowprops=arrow, annotation_clip=False)
        t.set_gid("point_label")


def label_points(fig, axes, items, layout):
    """Names on the points where every name finds a clear place, else numbers on the
    points (the same number for a pipeline on every panel, in order of build time) and
    a key of them below the panels. layout(key) fixes the figure's layout."""
    layout(None)
    plans = []
    for ax, its in zip(axes, items):
        plans.append(plan_labels(ax, its))
        if plans[-1] is None:
            break
    else:
        for ax, plan in zip(axes, plans):
            draw_labels(ax, plan)
        return
    names = []
    for x, _, text in sorted(it for its in items for it in its):
        if text not in names:
            names.append(text)
    number = {n: str(i + 1) for i, n in enumerate(names)}
    layout([f"{number[n]}: {n}" for n in names])
    for ax, its in zip(axes, items):
        draw_labels(ax, plan_labels(ax, [(x, y, number[t]) for x, y, t in its], force=True))


# ---------------------------------------------------------------- speed vs quality

def sah_label(r):
    return "SAH cost (ct=%g, ci=%g)" % (r["sah"]["ct"], r["sah"]["ci"])


def draw_points(ax, rs, fy):
    """Build time (x, min-max bars) against fy per result; Embree's builders apart.
    Returns [(x, y, label)] for the point labels."""
    items = []
    for emb, style, label in ((False, OURS_STYLE, "bvhlab builders"), (True, EMBREE_STYLE, "Embree rtcBuildBVH")):
        pts = [(cost_ms(r), fy(r), spread(cost_range(r)), r["pipeline"]) for r in rs
               if is_embree(r) == emb and fy(r) is not None and cost_ms(r) > 0]
        if not pts:
            continue
        ax.errorbar([p[0] for p in pts], [p[1] for p in pts],
                    xerr=[[p[2][0] for p in pts], [p[2][1] for p in pts]], ls="none", ms=6, capsize=2,
                    elinewidth=0.8, zorder=3, label=label, **style)
        items += [(p[0], p[1], p[3]) for p in pts]
    front = pareto([(x, y) for x, y, _ in items])
    if len(front) > 1:
        ax.plot([p[0] for p in front], [p[1] for p in front], "--", color="gray", lw=1, label="Pareto front", zorder=2)
    return items


def draw_native(ax, rs):
    """Embree's production BVH (rtcCommitScene), when the results timed it: its build
    times as vertical lines. Returns them."""
    native = next((r["embree_native"] for r in rs if "build_time_ms" in (r.get("embree_native") or {})), None)
    if not native:
        return []
    xs = []
    for q, ls in [(native, ":")] + [(o, "-.") for o in native.get("other", []) if "build_time_ms" in o]:
        xs.append(q["build_time_ms"]["median"])
        ax.axvline(xs[-1], color="tab:red", ls=ls, lw=1, label=f"Embree native scene build ({q['quality']}, median)")
    return xs


def chart_speed_quality(results, o):
    ok = [r for r in results if measured(r) and "sah" in r and not is_animation(r)]
    groups = group_by(ok, lambda r: (r["scene"]["name"], r["build"]["threads"]))
    multi_threads = len({t for _, t in groups}) > 1
    if not groups:
        o.skip("speed_vs_quality: no result with a build and its SAH")
    for (scene, threads), rs in groups.items():
        panels = [(sah_label(rs[0]), lambda r: r["sah"]["cost"])]
        panels += [(f"node + triangle tests per {s} ray (measured mean)", lambda r, s=s: tests_per_ray(r, s))
                   for s in ray_sets(rs)]
        fig, axes = panel_grid(len(panels), 6.8, 5.6)
        labels = []
        for ax, (ylabel, fy) in zip(axes, panels):
            labels.append(draw_points(ax, rs, fy))
            log_axis(ax, "x", [x for x, _, _ in labels[-1]] + draw_native(ax, rs))
            ax.set(xlabel=TIME_LABEL.replace("median (ms;", "median, min-max bars (ms, log;"), ylabel=ylabel,
                   title=ylabel.split(" (")[0])
            ax.grid(True, which="both", alpha=0.3)
            ax.margins(0.12)
        tri = rs[0]["scene"]["triangles"]
        title = f"Speed vs quality: {scene} ({tri:,} triangles), {threads_text(threads)}\n{o.machine}"
        label_points(fig, axes, labels, lambda key: finish_layout(fig, title, axes, key=key))
        o.save(fig, f"speed_vs_quality_{safe(scene)}" + (f"_t{threads}" if multi_threads else ""))


# ---------------------------------------------------------------- parameter sweeps

def stages_of(r):
    """The pipeline's stages: its builder and its passes in order."""
    return (builder_of(r),) + tuple(p.get("pass", "?") for p in passes_of(r))


def params_of(r):
    """Every resolved parameter of a result: builder and common keys by name, a pass's
    keys as pass.key (pass#k.key for the k-th repeat of a pass)."""
    cfg = r.get("config") or {}
    out = {k: v for k, v in cfg.items() if k not in ("builder", "passes")}
    seen = {}
    for p in passes_of(r):
        name = p.get("pass", "?")
        seen[name] = seen.get(name, 0) + 1
        prefix = name if seen[name] == 1 else f"{name}#{seen[name]}"
        out.update({f"{prefix}.{k}": v for k, v in p.items() if k != "pass"})
    return {k: json.dumps(v) if isinstance(v, (list, dict)) else v for k, v in out.items()}


def swept_params(rs):
    """Parameters with several values among results sharing their pipeline stages."""
    values = {}
    for r in rs:
        for k, v in params_of(r).items():
            values.setdefault(k, set()).add(v)
    return sorted(k for k, vs in values.items() if len(vs) > 1)


def find_sweeps(results):
    """{(scene, param): [(series label, threads, results)]}, a series per thread count
    and value of the other swept parameters, and {scene: results in no sweep}."""
    ok = [r for r in results if measured(r) and "sah" in r and r.get("config") and not is_animation(r)]
    sweeps, in_sweep = {}, set()
    for (scene, stages), rs in group_by(ok, lambda r: (r["scene"]["name"], stages_of(r))).items():
        swept = swept_params(rs)
        for param in swept:
            others = [k for k in swept if k != param]

            def series_key(r):
                return (r["build"]["threads"],) + tuple(str(params_of(r).get(k)) for k in others)
            for sub_key, sub in group_by(rs, series_key).items():
                if len({params_of(r).get(param) for r in sub}) < 2:
                    continue
                label = "+".join(stages) + "".join(f", {k}={v}" for k, v in zip(others, sub_key[1:]))
                sweeps.setdefault((scene, param), []).append((label, sub_key[0], sub))
                in_sweep.update(id(r) for r in sub)
    rest = group_by([r for r in ok if id(r) not in in_sweep], lambda r: r["scene"]["name"])
    return sweeps, rest


def sweep_axis(ax, param, values):
    """x = the parameter: log scale when it spans more than 8x, ticks at the values (in
    order, evenly spaced, where they are not numbers). Returns value -> x."""
    ax.set_xlabel(param)
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        cats = sorted({str(v) for v in values})
        ax.set_xticks(range(len(cats)), cats)
        return lambda v: cats.index(str(v))
    vals = sorted(set(values))
    if vals[0] > 0 and vals[-1] / vals[0] > 8:
        ax.set_xscale("log", base=2 if all(float(v).is_integer() for v in vals) else 10)
        ax.set_xlabel(param + " (log scale)")
    ax.set_xticks(vals, [f"{v:g}" for v in vals])
    ax.xaxis.set_minor_formatter(NullFormatter())
    return float


def sweep_panels(rs):
    """(title, y label, value, error bars) of each panel of a sweep chart."""
    none = lambda r: (0.0, 0.0)
    panels = [("SAH cost", sah_label(rs[0]), lambda r: r["sah"]["cost"], none),
              ("build time, median, min-max bars", "ms (embree_*: the rtcBuildBVH call alone)", cost_ms,
               lambda r: spread(cost_range(r)))]
    for s in ray_sets(rs):
        if any(mrays(r, s) for r in rs):
            panels.append((f"{s} rays, 1 thread", "Mrays/s (median, min-max bars)", lambda r, s=s: mrays(r, s),
                           lambda r, s=s: mrays_spread(r, s)))
        else:
            panels.append((f"{s} rays", f"node + triangle tests per {s} ray", lambda r, s=s: tests_per_ray(r, s), none))
    return panels


def draw_sweep_series(ax, series, param, to_x, fy, fe, several_threads):
    for k, (label, t, sub) in enumerate(series):
        pts = sorted((to_x(params_of(r)[param]), fy(r), fe(r)) for r in sub if fy(r) is not None)
        if pts:
            ax.errorbar([p[0] for p in pts], [p[1] for p in pts], yerr=[[p[2][0] for p in pts], [p[2][1] for p in pts]],
                        marker="o", ms=4, lw=1.2, capsize=3, color=f"C{k % 10}",
                        label=label + (f", {threads_text(t)}" if several_threads else ""))


def draw_references(ax, refs, fy, threads_shown, several_threads, first_colour):
    """The scene's other pipelines as horizontal lines. The panel's range is the sweep's
    (widened by half its height to take in near references); a reference beyond it is
    named at the panel's edge with its value, so it does not flatten the sweep."""
    ax.autoscale_view()
    lo, hi = ax.get_ylim()
    pad = 0.5 * (hi - lo)
    beyond = {True: [], False: []}
    for k, r in enumerate(refs):
        y = fy(r)
        if y is None or r["build"]["threads"] not in threads_shown:
            continue
        label = r["pipeline"] + (f", {threads_text(r['build']['threads'])}" if several_threads else "")
        if lo - pad <= y <= hi + pad:
            ax.axhline(y, ls=(0, (4, 2)), lw=1, color=f"C{(first_colour + k) % 10}", label=f"{label} (reference)")
            lo, hi = min(lo, y), max(hi, y)
        else:
            beyond[y > hi].append(f"{label}: {y:.3g}")
    room = 0.08 * (hi - lo)  # for the notes of references beyond the panel
    ax.set_ylim(lo - room * bool(beyond[False]), hi + room * bool(beyond[True]))
    for above, names in beyond.items():
        if names:
            ax.text(0.99, 0.98 if above else 0.02, ("above: " if above else "below: ") + ", ".join(names),
                    transform=ax.transAxes, ha="right", va="top" if above else "bottom", fontsize=7, color="0.3",
                    bbox=dict(facecolor="white", alpha=0.8, edgecolor="none", pad=1))


def chart_sweeps(results, o):
    sweeps, rest = find_sweeps(results)
    if not sweeps:
        o.skip("sweep_<param>_<scene>: no parameter takes several values among results of one pipeline")
    for (scene, param), series in sorted(sweeps.items()):
        rs = [r for _, _, sub in series for r in sub]
        threads = {t for _, t, _ in series}
        refs = (rest.get(scene) or [])[:8]
        panels = sweep_panels(rs + refs)
        fig, axes = panel_grid(len(panels), 6.0, 4.6)
        for ax, (title, ylabel, fy, fe) in zip(axes, panels):
            to_x = sweep_axis(ax, param, [params_of(r)[param] for r in rs])
            draw_sweep_series(ax, series, param, to_x, fy, fe, len(threads) > 1)
            draw_references(ax, refs, fy, threads, len(threads) > 1, len(series))
            ax.set(title=title, ylabel=ylabel)
            ax.grid(True, which="both", alpha=0.3)
        tri = rs[0]["scene"]["triangles"]
        finish_layout(fig, f"Sweep of {param}: {scene} ({tri:,} triangles), "
                           f"{threads_text(*sorted(threads))}\n{o.machine}", axes, legend_cols=3)
        o.save(fig, f"sweep_{safe(param)}_{safe(scene)}")


# ---------------------------------------------------------------- scaling

SUBDIV = re.compile(r"@subdiv=\d+")
PROC_N = re.compile(r"^(proc:[^:@]+)(?::([^@]*))?")


def size_base(name):
    """The scene a name is at some size of: X@subdiv=K and X are one mesh at several
    sizes, and so are proc:NAME scenes differing only in n."""
    name = SUBDIV.sub("", name)
    m = PROC_N.match(name)
    if not m:
        return name
    keys = [k for k in (m.group(2) or "").split(",") if k and not k.startswith("n=")]
    return m.group(1) + (":" + ",".join(keys) if keys else "") + name[m.end():]


def size_series(ok):
    """{base scene: results} of the bases seen at 2+ triangle counts."""
    fam = group_by(ok, lambda r: size_base(r["scene"]["name"]))
    return {b: rs for b, rs in fam.items() if len({r["scene"]["triangles"] for r in rs}) >= 2}


def thread_series(ok):
    """{pipeline: (scene, results)}: per pipeline, the largest scene it ran at 2+ thread counts."""
    out = {}
    for (p, scene), rs in group_by(ok, lambda r: (r["pipeline"], r["scene"]["name"])).items():
        if len({r["build"]["threads"] for r in rs}) < 2:
            continue
        if p not in out or rs[0]["scene"]["triangles"] > out[p][1][0]["scene"]["triangles"]:
            out[p] = (scene, rs)
    return out


def plain_number(v, _pos=None):
    return f"{v:,.0f}" if v >= 10 else f"{v:g}"


def auto_log(ax, axis, values):
    """A log scale where the values span more than 8x."""
    values = [v for v in values if v > 0]
    if values and max(values) / min(values) > 8:
        log_axis(ax, axis, values)


def log_axis(ax, axis, values):
    """A log scale; where the values span up to 100x its ticks are written out, at 1, 2
    and 5 times the powers of ten (every multiple up to 10x)."""
    values = [v for v in values if v > 0]
    a = getattr(ax, f"{axis}axis")
    getattr(ax, f"set_{axis}scale")("log")
    span = max(values) / min(values) if values else math.inf
    if span <= 100:
        a.set_major_locator(LogLocator(base=10, subs=range(1, 10) if span <= 10 else (1, 2, 5)))
        a.set_major_formatter(FuncFormatter(plain_number))
        a.set_minor_formatter(NullFormatter())


def colours(pipelines):
    """One colour per pipeline, the same on every panel of a chart."""
    return {p: f"C{i % 10}" for i, p in enumerate(sorted(set(pipelines)))}


def draw_sizes(ax_time, ax_rate, families, colour):
    xs, ts, rates = [], [], []
    for k, (base, rs) in enumerate(sorted(families.items())):
        for p, prs in sorted(group_by(rs, lambda r: r["pipeline"]).items()):
            max_t = max(r["build"]["threads"] for r in prs)
            pts = sorted((r["scene"]["triangles"], cost_ms(r), spread(cost_range(r))) for r in prs
                         if r["build"]["threads"] == max_t and r["scene"]["triangles"] > 0)
            if len(pts) < 2:
                continue
            label = p + (f" ({base})" if len(families) > 1 else "") + f", {threads_text(max_t)}"
            style = dict(marker="s" if is_embree(prs[0]) else "o", ms=4, lw=1, label=label, color=colour[p],
                         ls=["-", "--", ":", "-."][k % 4])
            ax_time.errorbar([a for a, _, _ in pts], [b for _, b, _ in pts],
                             yerr=[[e[0] for _, _, e in pts], [e[1] for _, _, e in pts]], capsize=2, **style)
            ax_rate.plot([a for a, _, _ in pts], [a / b / 1e3 for a, b, _ in pts], **style)
            xs += [a for a, _, _ in pts]
            ts += [b for _, b, _ in pts]
            rates += [a / b / 1e3 for a, b, _ in pts]
    for ax, ys in ((ax_time, ts), (ax_rate, rates)):
        auto_log(ax, "x", xs)
        auto_log(ax, "y", ys)
    ax_time.set(xlabel="triangles", ylabel=TIME_AXIS, title="build time vs scene size (most threads)")
    ax_rate.set(xlabel="triangles", ylabel="Mtris/s (triangles / median build time)", title="build throughput")


def draw_threads(ax, series, colour):
    for p, (scene, rs) in sorted(series.items()):
        pts = sorted((r["build"]["threads"], cost_ms(r), spread(cost_range(r))) for r in rs)
        ax.errorbar([a for a, _, _ in pts], [b for _, b, _ in pts],
                    yerr=[[e[0] for _, _, e in pts], [e[1] for _, _, e in pts]], color=colour[p],
                    marker="s" if is_embree(rs[0]) else "o", ms=4, lw=1, capsize=2, label=f"{p} ({scene})")
    counts = sorted({r["build"]["threads"] for _, rs in series.values() for r in rs})
    ax.set_xticks(counts, [str(c) for c in counts])
    ax.set(xlabel="threads", ylabel=TIME_AXIS, title="build time vs threads (largest scene each ran on)")


def listed(names, most=6):
    names = sorted(names)
    return ", ".join(names[:most]) + (f" and {len(names) - most} more" if len(names) > most else "")


def chart_scaling(results, o):
    ok = [r for r in results if measured(r) and not is_animation(r)]
    if not ok:
        o.skip("scaling: no measured build outside an animation")
        return
    families, threads = size_series(ok), thread_series(ok)
    if not families:
        o.skip(f"scaling (size panels): the scenes ({listed({r['scene']['name'] for r in ok})}) are not one mesh "
               "at several sizes (the size series takes X with X@subdiv=K, or proc: scenes differing only in n)")
    if not threads:
        o.skip("scaling (threads panel): no pipeline ran at 2+ thread counts on one scene")
    if not families and not threads:
        return
    fig, axes = panel_grid(2 * bool(families) + bool(threads), 6.4, 5.0)
    colour = colours(r["pipeline"] for r in ok)
    if families:
        draw_sizes(axes[0], axes[1], families, colour)
    if threads:
        draw_threads(axes[-1], threads, colour)
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    finish_layout(fig, f"Scaling: build time, median with min-max bars ({EMBREE_NOTE})\n{o.machine}")
    o.save(fig, "scaling")


# ---------------------------------------------------------------- refit

# Stage properties from the registry (`bvhlab builders --json`, handed over by `bvhlab
# plot` as --registry FILE): the passes that move a tree to another scene, and the
# builders of other libraries. Without a registry, today's names.
REGISTRY = {"target_passes": ["refit"], "reference": None}


def load_registry(path):
    if not path:
        return
    with open(path) as f:
        stages = json.load(f)["stages"]
    REGISTRY["target_passes"] = [e["name"] for e in stages if e["kind"] == "pass" and e["needs_target_scene"]]
    REGISTRY["reference"] = {e["name"] for e in stages if e["reference"]}


def target_stage_re():
    names = "|".join(re.escape(n) for n in REGISTRY["target_passes"]) or "(?!)"
    return re.compile(r"\+(?:" + names + r")(?=[:+]|$)(:[^+]*)?")


def without_refit(r):
    """The pipeline that rebuilds what r refits: r's pipeline without its refit stage."""
    return target_stage_re().sub("", r["pipeline"])


def same_without_refit(r, rb):
    """rb is r's pipeline less the refit stage: by config where both have it, else by name."""
    if r.get("config") and rb.get("config"):
        a = dict(r["config"], passes=[p for p in passes_of(r) if p.get("pass") not in REGISTRY["target_passes"]])
        return a == rb["config"]
    return rb["pipeline"] == without_refit(r)


def refit_series(refits, rebuilds, o):
    """{label: [(amplitude, SAH ratio, ms saved)]}; a pipeline whose rebuild is absent is skipped and said so."""
    series, missing = {}, set()
    for r in refits:
        frame = r["experiment"]["refit_to"]
        rb = next((b for b in rebuilds.get(frame, []) if same_without_refit(r, b)), None)
        refit_ms = next((stage_ms(r, n) for n in REGISTRY["target_passes"] if stage_ms(r, n) is not None), None)
        if rb is None:
            missing.add(r["pipeline"])
            continue
        if refit_ms is None:
            continue
        # The refit pipeline's own time includes its frame-0 build; what an animation
        # pays per frame is the refit stage alone.
        amp = float(frame.rsplit("=", 1)[1])
        label = f"{r['pipeline']} vs {without_refit(r)} rebuilt per frame"
        series.setdefault(label, []).append(
            (amp, r["sah"]["cost"] / rb["sah"]["cost"], rb["build"]["time_ms"]["median"] - refit_ms))
    for p in sorted(missing):
        o.skip(f"refit series {p}: the results hold no rebuild of {target_stage_re().sub('', p)} "
               "(the same pipeline without its refit stage) on the frames")
    return series


def chart_refit(results, o):
    refits = [r for r in results if (r.get("experiment") or {}).get("refit_to") and measured(r)]
    if not refits:
        o.skip("refit: no animation results")
        return
    rebuilds = group_by([r for r in results if measured(r) and not (r.get("experiment") or {}).get("refit_to")],
                        lambda r: r["scene"]["name"])
    series = refit_series(refits, rebuilds, o)
    if not series:
        o.skip("refit: no refit pipeline has its rebuild (the same pipeline without the refit stage) to compare with")
        return
    fig, axes = panel_grid(2, 6.8, 5.0)
    for label, pts in sorted(series.items()):
        pts.sort()
        axes[0].plot([a for a, _, _ in pts], [q for _, q, _ in pts], marker="o", label=label)
        axes[1].plot([a for a, _, _ in pts], [s for _, _, s in pts], marker="o", label=label)
    axes[0].axhline(1.0, color="gray", lw=0.8)
    axes[0].set(xlabel="deformation (frame amplitude)", ylabel="SAH refitted / SAH rebuilt", title="refit quality loss")
    axes[1].set(xlabel="deformation (frame amplitude)", ylabel="rebuild ms - refit stage ms (medians)",
                title="time saved per frame by refitting")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    base = refits[0]["scene"]["name"].split("@twist=")[0].split("@wave=")[0]
    finish_layout(fig, f"Refit over an animation: {base}, each refit against the same pipeline without "
                       f"its refit stage\n{o.machine}", axes, legend_cols=2)
    o.save(fig, "refit")


# ---------------------------------------------------------------- metrics vs measurement

def kendall_tau(xs, ys):
    n, s = len(xs), 0
    for i in range(n):
        for j in range(i + 1, n):
            a = (xs[i] - xs[j]) * (ys[i] - ys[j])
            s += (a > 0) - (a < 0)
    return 2.0 * s / (n * (n - 1)) if n > 1 else float("nan")


def r_squared(xs, ys):
    n = len(xs)
    mx, my = sum(xs) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs)
    syy = sum((y - my) ** 2 for y in ys)
    sxy = sum((x - mx) * (y - my) for x, y in zip(xs, ys))
    return (sxy * sxy / (sxx * syy)) if sxx > 0 and syy > 0 else float("nan")


def metric_points(results, set_name):
    """(scene, pipeline, SAH, EPO or None, ns per ray) of each result that traced set_name."""
    pts = []
    for r in results:
        m = mrays(r, set_name)
        if r.get("error") or is_animation(r) or "sah" not in r or not m:
            continue
        pts.append((r["scene"]["name"], r["pipeline"], r["sah"]["cost"], (r.get("epo") or {}).get("cost"), 1e3 / m))
    return pts


def draw_metric(ax, pts, mname, k, set_name, summary):
    lines = []
    for scene in sorted({p[0] for p in pts}):
        sp = [p for p in pts if p[0] == scene and p[k] is not None]
        if len(sp) < 2:
            continue
        xs, ys = [p[k] for p in sp], [p[4] for p in sp]
        ax.scatter(xs, ys, label=scene, s=30)
        r2, tau = r_squared(xs, ys), kendall_tau(xs, ys)
        summary.setdefault(scene, {})[mname] = {"r2": r2, "kendall_tau": tau, "n": len(sp), "ray_set": set_name}
        lines.append(f"{scene}: R²={r2:.2f} τ={tau:.2f}")
    ax.set(xlabel=f"{mname} cost", ylabel=f"measured time per {set_name} ray (ns, 1 thread)",
           title=f"{mname} vs measured {set_name} ray time")
    ax.grid(True, alpha=0.3)
    ax.text(0.02, 0.98, "\n".join(lines), transform=ax.transAxes, va="top", fontsize=8,
            bbox=dict(facecolor="white", alpha=0.8, edgecolor="gray"))
    if lines:
        ax.legend(fontsize=7, loc="lower right")


def chart_metrics(results, o):
    by_set = {s: metric_points(results, s) for s in ray_sets([r for r in results if not r.get("error")])}
    by_set = {s: p for s, p in by_set.items() if len(p) >= 3}
    if not by_set:
        o.skip("metric_vs_measurement: needs at least 3 results that traced one ray set")
        return
    has_epo = any(p[3] is not None for pts in by_set.values() for p in pts)
    metrics = [("SAH", 2)] + ([("EPO", 3)] if has_epo else [])
    fig, axes = plt.subplots(len(by_set), len(metrics), figsize=(7 * len(metrics), 5.2 * len(by_set)),
                             squeeze=False, dpi=DPI)
    per_set = {}
    for row, (set_name, pts) in zip(axes, by_set.items()):
        for ax, (mname, k) in zip(row, metrics):
            draw_metric(ax, pts, mname, k, set_name, per_set.setdefault(set_name, {}))
    finish_layout(fig, f"Quality metrics against measurement, per ray set ({', '.join(by_set)})\n{o.machine}")
    o.save(fig, "metric_vs_measurement")
    # per_scene: the first ray set, as before; per_ray_set: every one.
    o.side_file("metric_summary.json", {"schema": "bvhlab.metric_summary/1", "per_scene": next(iter(per_set.values())),
                                        "per_ray_set": per_set})


# ---------------------------------------------------------------- level of detail

def trace_ns(r, set_name):
    m = mrays(r, set_name)
    return 1e3 / m if m else None


def draw_lod_panel(ax, by_p, fx, fy, xlabel, ylabel):
    xs, ys = [], []
    for p, prs in sorted(by_p.items()):
        pts = sorted((r["scene"]["lod"]["ratio"], fx(r), fy(r)) for r in prs)
        pts = [q for q in pts if q[1] is not None]
        if not pts:
            continue
        ax.plot([q[1] for q in pts], [q[2] for q in pts], marker="s" if is_embree(prs[0]) else "o",
                ms=4, lw=1, label=p)
        for ratio, x, y in pts:
            ax.annotate(f"{ratio:g}", (x, y), textcoords="offset points", xytext=(3, 3), fontsize=6)
        xs += [q[1] for q in pts]
        ys += [q[2] for q in pts]
    auto_log(ax, "x", xs)
    # Errors are >= 0: symlog from 0 up (linear below 1e-4), so no negative tick appears.
    ax.set_yscale("symlog", linthresh=1e-4)
    ax.set_ylim(0, 2 * max(ys + [1e-4]))
    ax.set(xlabel=xlabel, ylabel=ylabel)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)


def chart_lod(results, o):
    lods = [r for r in results if measured(r) and (r.get("scene") or {}).get("lod")]
    if not lods:
        o.skip("lod_tradeoff: no @lod results")
        return
    for full, rs in sorted(group_by(lods, lambda r: r["scene"]["lod"]["full"]).items()):
        cols = [(TIME_LABEL, cost_ms)]
        cols += [(f"trace time per {s} ray (ns, 1 thread)", lambda r, s=s: trace_ns(r, s)) for s in ray_sets(rs)[:1]]
        rows = [("Hausdorff / bbox diagonal", lambda r: r["scene"]["lod"]["hausdorff"]),
                ("primary rays that differ (hit/miss or > %g diag)" %
                 rs[0]["scene"]["lod"]["image_diff"]["tolerance_rel"],
                 lambda r: r["scene"]["lod"]["image_diff"]["fraction"])]
        fig, axes = plt.subplots(len(rows), len(cols), figsize=(7 * len(cols), 4.6 * len(rows)), squeeze=False,
                                 dpi=DPI)
        by_p = group_by(rs, lambda r: r["pipeline"])
        for i, (ylabel, fy) in enumerate(rows):
            for k, (xlabel, fx) in enumerate(cols):
                draw_lod_panel(axes[i][k], by_p, fx, fy, xlabel, ylabel)
        tri = max(r["scene"]["lod"]["triangles_full"] for r in rs)
        finish_layout(fig, f"Level of detail: error vs cost, {full} ({tri:,} triangles at R=1; labels: R)\n{o.machine}")
        o.save(fig, f"lod_tradeoff_{safe(full)}")


# ---------------------------------------------------------------- layouts

def layout_width(r):
    """The width of what r's rays traversed; results without a layout block traced the
    binary tree."""
    return (r.get("layout") or {}).get("width", 2)


def layout_variant(r):
    """What tells apart layouts of one width: the collapse and any other parameter the
    experiment file set (bvh8:collapse=sah,max_leaf_size=4 -> "sah, max_leaf_size=4")."""
    lay = r.get("layout") or {}
    if layout_width(r) == 2:
        return None
    text = (r.get("experiment") or {}).get("layout", "")
    rest = [kv for kv in text.partition(":")[2].split(",") if kv and not kv.startswith("collapse=")]
    return ", ".join([lay.get("collapse", "?")] + rest)


def build_key(r):
    """Results of one build: the layouts of one (scene, pipeline, threads) configuration."""
    return (r["scene"]["name"], r["pipeline"], (r.get("build") or {}).get("threads"),
            (r.get("experiment") or {}).get("name"), (r.get("experiment") or {}).get("refit_to"),
            json.dumps(r.get("refit"), sort_keys=True))


def one_per_build(results):
    """Each build once: the results of its other layouts repeat its build time and SAH
    and would stand on one another in the build charts; the bvh2 result where there is
    one, else the first."""
    out, index = [], {}
    for r in results:
        if r.get("error"):
            out.append(r)
            continue
        k = build_key(r)
        if k not in index:
            index[k] = len(out)
            out.append(r)
        elif layout_width(r) == 2 and layout_width(out[index[k]]) != 2:
            out[index[k]] = r
    return out


def layout_lines(rs):
    """{(pipeline, variant): [(width, result)]}: the wide results of each collapse, each
    line starting at the pipeline's bvh2 result."""
    by_pipeline = group_by(rs, lambda r: r["pipeline"])
    lines = {}
    for p, prs in by_pipeline.items():
        binary = [r for r in prs if layout_width(r) == 2][:1]
        variants = sorted({layout_variant(r) for r in prs if layout_width(r) != 2})
        for v in variants or [None]:
            pts = binary + [r for r in prs if layout_width(r) != 2 and layout_variant(r) == v]
            lines[(p, v)] = sorted(((layout_width(r), r) for r in pts), key=lambda q: q[0])
    return lines


def layout_panels(set_name):
    def counter(name):
        return lambda r: ((ray_stats(r, set_name) or {}).get(name) or {}).get("mean")
    return [(f"nodes entered per {set_name} ray", "node_visits (mean)", counter("node_visits"), None),
            (f"box tests per {set_name} ray", "node_tests (mean; child boxes tested)", counter("node_tests"), None),
            (f"triangle tests per {set_name} ray", "tri_tests (mean)", counter("tri_tests"), None),
            (f"{set_name} rays, 1 thread", "Mrays/s (median, min-max bars)", lambda r: mrays(r, set_name),
             lambda r: mrays_spread(r, set_name))]


def draw_native_rate(ax, rs, set_name):
    """Embree's native BVH on the same rays, once per scene: a horizontal line."""
    r = next((r for r in rs if ((r.get("embree_native") or {}).get("rays") or {}).get(set_name)), None)
    m = r["embree_native"]["rays"][set_name].get("mrays_per_s") if r else None
    if m:
        ax.axhline(m, color="tab:red", ls=":", lw=1.2, label="Embree native BVH (rtcCommitScene, medium)")


def chart_layouts(results, o):
    ok = [r for r in results if not r.get("error") and r.get("rays") and "sah" in r and not is_animation(r)]
    if len({layout_width(r) for r in ok}) < 2:
        o.skip("layout_width_<scene>_<set>: the results hold one layout width (an experiment's \"layouts\" gives more)")
        return
    groups = group_by(ok, lambda r: (r["scene"]["name"], r["build"]["threads"]))
    multi_threads = len({t for _, t in groups}) > 1
    for (scene, threads), rs in groups.items():
        widths = sorted({layout_width(r) for r in rs})
        if len(widths) < 2:
            o.skip(f"layout_width_{safe(scene)}: one layout width on this scene")
            continue
        lines = layout_lines(rs)
        colour = colours(p for p, _ in lines)
        styles = {v: ls for v, ls in zip(sorted({v for _, v in lines}, key=str), ["-", "--", ":", "-."] * 4)}
        for set_name in ray_sets(rs):
            panels = layout_panels(set_name)
            fig, axes = panel_grid(len(panels), 5.4, 4.4, ncols_max=4)
            for ax, (title, ylabel, fy, fe) in zip(axes, panels):
                for (p, v), pts in sorted(lines.items(), key=lambda q: (q[0][0], str(q[0][1]))):
                    pts = [(w, fy(r), fe(r) if fe else (0.0, 0.0)) for w, r in pts if fy(r) is not None]
                    if not pts:
                        continue
                    ax.errorbar([q[0] for q in pts], [q[1] for q in pts],
                                yerr=[[q[2][0] for q in pts], [q[2][1] for q in pts]] if fe else None,
                                marker="s" if p.startswith("embree") else "o", ms=4, lw=1.2, capsize=2,
                                color=colour[p], ls=styles[v], label=p + (f", {v}" if v else ""))
                if fe:
                    draw_native_rate(ax, rs, set_name)
                ax.set_xticks(widths, [str(w) for w in widths])
                ax.set(title=title, xlabel="width (children per node)", ylabel=ylabel)
                ax.set_ylim(bottom=0)
                ax.grid(True, alpha=0.3)
            tri = rs[0]["scene"]["triangles"]
            finish_layout(fig, f"Layouts: {set_name} rays against the width, {scene} ({tri:,} triangles), "
                               f"{threads_text(threads)}\n{o.machine}", axes, legend_cols=4)
            o.save(fig, f"layout_width_{safe(scene)}_{safe(set_name)}" + (f"_t{threads}" if multi_threads else ""))


# ---------------------------------------------------------------- advice

def chart_advice(data, o):
    ranking = data.get("ranking") or []
    if not ranking:
        fail("the advice file has an empty ranking")
    n = max(1, data.get("rays", 1))
    cross = [c["rays"] for c in data.get("crossovers", []) if c.get("rays", 0) > 0]
    lo = max(1.0, min([n] + cross) / 100.0)
    hi = max([n] + cross) * 100.0
    xs = [lo * (hi / lo) ** (i / 200.0) for i in range(201)]
    fig, ax = plt.subplots(figsize=(9, 5.6), dpi=DPI)
    for e in ranking:
        ys = [e["build_ms"] + x * e["ns_per_ray"] * 1e-6 for x in xs]
        ax.plot(xs, ys, lw=1.4, ls="--" if e.get("reference", e["pipeline"].startswith("embree")) else "-",
                label=e["pipeline"])
    ax.axvline(n, color="black", lw=0.8, ls=":")
    ax.annotate(f"N = {n:,}", (n, 0), xycoords=("data", "axes fraction"), textcoords="offset points",
                xytext=(4, 8), fontsize=8)
    by_name = {e["pipeline"]: e for e in ranking}
    for c in data.get("crossovers", []):
        e = by_name.get(c["below"])
        if e and c["rays"] > 0:
            y = e["build_ms"] + c["rays"] * e["ns_per_ray"] * 1e-6
            ax.scatter([c["rays"]], [y], color="black", zorder=4, s=22)
            ax.annotate(f"{c['below']} | {c['above']}\n{c['rays']:.3g} rays", (c["rays"], y),
                        textcoords="offset points", xytext=(5, -18), fontsize=7)
    ax.set(xscale="log", yscale="log", xlabel=f"{data.get('ray_set', 'primary')} rays traced",
           ylabel="predicted total time: build + rays x per-ray (ms)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    scene = (data.get("scene") or {}).get("name", "scene")
    machine = machine_of(data.get("tool"), o.machine)
    fig.suptitle(f"Which build pays off: {scene}, build on {data.get('build_threads', '?')} threads, "
                 f"tracing on {data.get('trace_threads', 1)}\n{machine}", fontsize=10)
    o.save(fig, f"advice_{safe(scene)}")


# ---------------------------------------------------------------- heatmaps
#
# Per-pixel traversal cost of the primary rays (the picture of Stich et al. 2009,
# Fig. 1), as `bvhlab eval --heatmap DIR` writes it: STEM.QUANTITY.npy (uint32, height x
# width, row 0 at the top) and its sidecar STEM.QUANTITY.json (bvhlab.heatmap/1).

HEATMAP_SCHEMA = "bvhlab.heatmap/1"
HEATMAP_CMAP = "turbo"
DIFF_CMAP = "RdBu_r"  # diverging, white at 0; red where the first heatmap costs more
QUANTITY_TEXT = {"node_tests": "node (box) tests", "tri_tests": "triangle tests",
                 "total_tests": "node + triangle tests"}
SIDECAR_FIELDS = ["scene", "label", "pipeline", "layout", "quantity", "width", "height", "camera", "npy", "dtype"]


def load_heatmap(path, side=None):
    """{path, side, data}: a sidecar and its counts, checked against each other."""
    if side is None:
        if not os.path.exists(path):
            fail(f"{path}: no such file (a heatmap's .npy needs the .json sidecar bvhlab eval --heatmap writes beside it)")
        side = read_json(path)
    if not isinstance(side, dict) or side.get("schema") != HEATMAP_SCHEMA:
        fail(f"{path}: not a {HEATMAP_SCHEMA} file")
    missing = [k for k in SIDECAR_FIELDS if k not in side]
    if missing or not isinstance(side["scene"], dict) or "name" not in side["scene"]:
        fail(f"{path}: a heatmap sidecar without {', '.join(missing or ['scene.name'])}")
    import_numpy()
    npy = os.path.join(os.path.dirname(path), side["npy"])
    try:
        data = np.load(npy, allow_pickle=False)
    except OSError as e:
        fail(f"{npy}: {e.strerror or e}")
    except ValueError as e:
        fail(f"{npy}: not a .npy file ({e})")
    want = (side["height"], side["width"])
    if data.shape != want or data.dtype != np.dtype(side["dtype"]):
        fail(f"{npy}: holds {data.dtype.str} {'x'.join(map(str, data.shape))}, its sidecar {path} says "
             f"{side['dtype']} {want[0]}x{want[1]}")
    return {"path": path, "side": side, "data": data}


def heatmaps_in_dir(d, allow_empty=False):
    found = []
    for name in sorted(os.listdir(d)):
        path = os.path.join(d, name)
        if not name.endswith(".json") or not os.path.isfile(path):
            continue
        data = read_json(path)
        if isinstance(data, dict) and data.get("schema") == HEATMAP_SCHEMA:
            found.append(load_heatmap(path, data))
    if not found and not allow_empty:
        fail(f"{d}: holds no heatmaps (the .json sidecars bvhlab eval --heatmap writes)")
    return found


def heatmap_groups(hms):
    """One figure shows one picture: the heatmaps of one scene (name and hash),
    resolution and camera form a group; each group gets its own figures. Repeated files
    (a directory and a file in it) count once. Sets each heatmap's name (unique in its
    group) and returns [{"tag", "heatmaps"}], "tag" naming the group's figures."""
    seen, groups = set(), {}
    for h in hms:
        real = os.path.realpath(h["path"])
        if real in seen:
            continue
        seen.add(real)
        s = h["side"]
        key = (s["scene"]["name"], s["scene"].get("hash"), s["width"], s["height"], (s["camera"] or {}).get("name"))
        groups.setdefault(key, []).append(h)
    # By the scene alone, as before groups, unless one call holds a scene at several
    # resolutions or cameras (or two scenes of one name): their figures need more.
    per_scene = {}
    for key in groups:
        per_scene.setdefault(safe(key[0]), []).append(key)
    out = []
    for key, members in groups.items():
        name, digest, width, height, camera = key
        tag = safe(name)
        if len(per_scene[tag]) > 1:
            tag += f"_{width}x{height}_{safe(str(camera))}"
            if sum(1 for k in per_scene[safe(name)] if k[2:] == key[2:]) > 1:
                tag += f"_{safe(str(digest))}"
        one_layout = len({h["side"]["layout"] for h in members}) == 1
        by_key = {}
        for h in members:
            s = h["side"]
            h["name"] = s["label"] if one_layout else f"{s['label']} [{s['layout']}]"
            k = (h["name"], s["quantity"])
            if k in by_key:
                fail(f"two heatmaps of {h['name']} ({s['quantity']}): {by_key[k]['path']} and {h['path']}")
            by_key[k] = h
        out.append({"tag": tag, "heatmaps": members})
    return out


def resolve_name(token, hms):
    """The heatmap name a --diff token means: a name, or a label or pipeline that names
    one heatmap name alone."""
    names = list(dict.fromkeys(h["name"] for h in hms))
    if token in names:
        return token
    for field in ("label", "pipeline", "tree"):
        hit = list(dict.fromkeys(h["name"] for h in hms if h["side"].get(field) == token))
        if len(hit) == 1:
            return hit[0]
        if len(hit) > 1:
            fail(f"--diff: {token} names several heatmaps ({', '.join(hit)}); give one of these names")
    return None


def parse_diff(text, hms):
    """(A, B) from "A,B" in one group's heatmaps, or None where the group lacks either;
    a name may hold commas (a pipeline's parameters), so every comma is tried as the
    separator."""
    for i, c in enumerate(text):
        if c != ",":
            continue
        a, b = resolve_name(text[:i], hms), resolve_name(text[i + 1:], hms)
        if a and b:
            if a == b:
                fail(f"--diff {text}: names {a} twice")
            return a, b
    return None


def diffs_of(text, groups):
    """--diff per group: [(group, A, B)] for every group holding both; refused where
    none does."""
    found = [(g, *ab) for g in groups for ab in [parse_diff(text, g["heatmaps"])] if ab]
    if not found:
        names = list(dict.fromkeys(h["name"] for g in groups for h in g["heatmaps"]))
        where = " (in no one scene, resolution and camera)" if len(groups) > 1 else ""
        fail(f"--diff {text}: not two of the heatmaps given, as A,B{where} (they are: {', '.join(names)})")
    return found


def quantities_of(hms):
    order = list(QUANTITY_TEXT)
    qs = {h["side"]["quantity"] for h in hms}
    return [q for q in order if q in qs] + sorted(qs - set(order))


def heatmap_norm(vmax, log):
    if log:
        return colors.LogNorm(vmin=1, vmax=max(2, vmax))
    return colors.Normalize(vmin=0, vmax=max(1, vmax))


def heatmap_cmap(log):
    # On a log scale a pixel of 0 tests has no colour of the scale: it is drawn grey.
    return matplotlib.colormaps[HEATMAP_CMAP].with_extremes(bad="0.75") if log else HEATMAP_CMAP


def shown(data, log):
    return np.ma.masked_equal(data, 0) if log else data


def bar_label(quantity, log):
    # Kept short: a colour bar is no taller than its image row, and a longer label
    # ran off the figure's top.
    text = f"{QUANTITY_TEXT.get(quantity, quantity)} per pixel"
    return text + (" (log; grey: 0)" if log else "")


def image_axes(ax, title):
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title, fontsize=9)


def caption(h):
    s = h["side"]
    cam = (s["camera"] or {}).get("name", "?")
    return f"{s['scene']['name']}, primary rays, {s['width']}x{s['height']} pixels, {cam} camera"


def stats_text(data):
    return f"mean {data.mean():.2f}, max {int(data.max())}"


def chart_heatmaps(group, o, log):
    """Per quantity, every tree's heatmap of one group side by side on one colour scale.
    No machine in the title: the counts do not depend on it."""
    hms, tag = group["heatmaps"], group["tag"]
    for q in quantities_of(hms):
        panels = [h for h in hms if h["side"]["quantity"] == q]
        vmax = max(int(h["data"].max()) for h in panels)
        norm, cmap = heatmap_norm(vmax, log), heatmap_cmap(log)
        n = len(panels)
        ncols = min(n, 4)
        nrows = (n + ncols - 1) // ncols
        # Constrained: the title and panel titles get their own room (one panel's figure
        # is narrow, and the title ran into the panel's).
        fig, axes = plt.subplots(nrows, ncols, figsize=(3.6 * ncols + 1.2, 3.9 * nrows), squeeze=False, dpi=DPI,
                                 layout="constrained")
        flat = [ax for row in axes for ax in row]
        for ax in flat[n:]:
            ax.set_visible(False)
        for ax, h in zip(flat, panels):
            im = ax.imshow(shown(h["data"], log), cmap=cmap, norm=norm, interpolation="nearest")
            image_axes(ax, f"{h['name']} ({h['side']['kernel']})\n{stats_text(h['data'])}")
        fig.colorbar(im, ax=flat[:n], shrink=0.85, label=bar_label(q, log))
        fig.suptitle(f"{QUANTITY_TEXT.get(q, q)} per primary ray, one colour scale\n{caption(panels[0])}",
                     fontsize=10)
        o.save(fig, f"heatmaps_{tag}_{q}" + ("_log" if log else ""),
               {"cmap": HEATMAP_CMAP, "scale": "log" if log else "linear", "vmin": float(norm.vmin),
                "vmax": float(norm.vmax),
                "panels": [{"name": h["name"], "file": h["path"], "mean": float(h["data"].mean()),
                            "max": int(h["data"].max())} for h in panels]})


def chart_heatmap_diff(group, o, a, b, percentile=None):
    """A minus B per pixel of one group, per quantity both have, on a range symmetric
    about 0: +- the largest absolute difference, or its `percentile` (--diff-range),
    so that a few outlier pixels do not wash out the rest (those beyond are drawn in
    the end colours)."""
    hms, tag = group["heatmaps"], group["tag"]
    for q in quantities_of(hms):
        ha = next((h for h in hms if h["name"] == a and h["side"]["quantity"] == q), None)
        hb = next((h for h in hms if h["name"] == b and h["side"]["quantity"] == q), None)
        if not ha or not hb:
            o.skip(f"heatmap_diff_{tag}_{q}: only one of {a} and {b} has a {q} heatmap")
            continue
        d = ha["data"].astype(np.int64) - hb["data"].astype(np.int64)
        lim = max(1, int(np.abs(d).max())) if percentile is None else \
            max(1.0, float(np.percentile(np.abs(d), percentile)))
        fig, ax = plt.subplots(figsize=(5.6, 4.9), dpi=DPI, layout="constrained")
        im = ax.imshow(d, cmap=DIFF_CMAP, norm=colors.Normalize(vmin=-lim, vmax=lim), interpolation="nearest")
        clipped = "" if percentile is None else f"; colours clipped at the {percentile:g}th percentile, +-{lim:g}"
        image_axes(ax, f"{a} minus {b}: mean {d.mean():+.3f}, range {int(d.min())} to {int(d.max())}{clipped}\n"
                       f"red: {a} costs more, blue: {b} costs more")
        fig.colorbar(im, ax=ax, shrink=0.9, label=f"difference in {QUANTITY_TEXT.get(q, q)} per pixel")
        fig.suptitle(caption(ha), fontsize=9)
        o.save(fig, f"heatmap_diff_{tag}_{q}_{safe(a)}_minus_{safe(b)}",
               {"cmap": DIFF_CMAP, "scale": "linear", "vmin": float(-lim), "vmax": float(lim), "center": 0.0,
                "minuend": a, "subtrahend": b, "mean": float(d.mean()), "range_percentile": percentile})


def draw_single_heatmaps(hms, out):
    """What eval --heatmap draws: each heatmap alone, with its colour bar, as the PNG its
    sidecar names; nothing on stdout (eval may be writing its JSON there)."""
    for h in hms:
        s = h["side"]
        fig, ax = plt.subplots(figsize=(5.4, 4.9), dpi=DPI)
        im = ax.imshow(h["data"], cmap=HEATMAP_CMAP, norm=heatmap_norm(int(h["data"].max()), False),
                       interpolation="nearest")
        image_axes(ax, f"{caption(h)}\n{s['label']}, {s['layout']} ({s['kernel']}): {stats_text(h['data'])}")
        fig.colorbar(im, ax=ax, shrink=0.9, label=bar_label(s["quantity"], False))
        save_figure(fig, os.path.join(out, s["png"]), "png")
        plt.close(fig)


# ---------------------------------------------------------------- main

def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("inputs", nargs="+", metavar="FILE")
    ap.add_argument("--out", required=True)
    ap.add_argument("--machine", default="")
    ap.add_argument("--registry", default="", help="bvhlab builders --json output (bvhlab plot passes it)")
    ap.add_argument("--log", action="store_true", help="heatmaps on a log colour scale")
    ap.add_argument("--diff", default="", metavar="A,B", help="also heatmap A minus heatmap B")
    ap.add_argument("--diff-range", type=float, default=None, metavar="P",
                    help="the difference's colour range: the P-th percentile of |A - B| (default: its maximum)")
    ap.add_argument("--single", action="store_true", help="each heatmap alone, as its sidecar's PNG (eval --heatmap)")
    a = ap.parse_args()
    load_registry(a.registry)
    results, advice, heatmaps = load_inputs(a.inputs)
    # Every check before the first file: a refused call writes nothing.
    groups = heatmap_groups(heatmaps) if heatmaps else []
    if not heatmaps and (a.log or a.diff):
        fail(f"{'--log' if a.log else '--diff'}: applies to heatmaps, and none of the inputs is one")
    diffs = diffs_of(a.diff, groups) if a.diff else []
    if a.diff_range is not None and (not a.diff or not 0 < a.diff_range <= 100):
        fail(f"--diff-range {a.diff_range:g}: " + ("a percentile in (0, 100]" if a.diff else "applies to --diff"))
    try:
        os.makedirs(a.out, exist_ok=True)
    except OSError as e:
        fail(f"--out {a.out}: cannot create the directory ({e.strerror})")
    import_matplotlib()
    if a.single:
        draw_single_heatmaps([h for g in groups for h in g["heatmaps"]], a.out)
        return
    tool = next((r["tool"] for r in results if r.get("tool")), None)
    o = Output(a.out, machine_of(tool, a.machine or "unknown machine"))
    for data in advice:
        chart_advice(data, o)
    for g in groups:
        chart_heatmaps(g, o, a.log)
    for g, da, db in diffs:
        chart_heatmap_diff(g, o, da, db, a.diff_range)
    for g in groups:
        if a.diff and all(g is not d[0] for d in diffs):
            o.skip(f"heatmap_diff_{g['tag']}_*: --diff {a.diff} names heatmaps these {g['tag']} ones do not hold")
    untimed = sorted({r["pipeline"] for r in results if not r.get("error") and not measured(r)})
    if untimed:
        o.skip(f"build-time charts of {listed(untimed)}: no timed build (a tree file read by eval); "
               "they are charted where no build time is needed (metric_vs_measurement)")
    if results:
        builds = one_per_build(results)
        if len(builds) < len(results):
            o.skip(f"{len(results) - len(builds)} result(s) in the build charts: each build is charted once (its "
                   "bvh2 result where there is one); its layouts are compared in layout_width_<scene>_<set>")
        for chart in (chart_speed_quality, chart_sweeps, chart_scaling, chart_refit, chart_metrics, chart_lod):
            chart(builds, o)
        chart_layouts(results, o)
    o.finish()


if __name__ == "__main__":
    main()
