"""Heatmap figures: per group and quantity every tree's heatmap side by side on one
colour scale (optionally logarithmic), the --diff A,B difference on a diverging scale,
and --single, each heatmap alone as the PNG its sidecar names (what `bvhlab eval
--heatmap` runs). heatmaps reads and groups them first.

Imports matplotlib: import it after common.import_matplotlib().
"""
import os

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
from matplotlib import colors

from .common import safe
from .figures import DPI, save_figure
from .heatmaps import QUANTITY_TEXT, quantities_of

HEATMAP_CMAP = "turbo"
DIFF_CMAP = "RdBu_r"  # diverging, white at 0; red where the first heatmap costs more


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
