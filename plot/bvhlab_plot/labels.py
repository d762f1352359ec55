"""Point labels: each point's name placed beside it where it covers no marker, no other
label and as little of the lines as can be; where some name finds no clear place, the
points carry numbers keyed below the panels instead.

Imports matplotlib: import it after common.import_matplotlib().
"""
import math

from matplotlib.collections import LineCollection
from matplotlib.text import Text

from .figures import box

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
