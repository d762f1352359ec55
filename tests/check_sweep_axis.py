#!/usr/bin/env python3
"""plot's sweep axis: a sweep that includes 0 (sbvh's alpha over 0, 1e-5 ... 1) gets a
symmetric-log axis on which every value has its own place and its own tick label;
one from a positive value over more than 8x a log axis; a narrow one a linear axis."""
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

sys.path.insert(0, os.path.join(sys.argv[1], "plot"))
from bvhlab_plot.charts import sweep_axis  # noqa: E402


def placed(values):
    fig, ax = plt.subplots(figsize=(6, 3))
    x = sweep_axis(ax, "alpha", values)
    ax.plot([x(v) for v in values], range(len(values)))
    fig.canvas.draw()
    # Where each tick's label lands, in pixels: no two may overlap.
    boxes = sorted((t.get_window_extent() for t in ax.get_xticklabels() if t.get_text()), key=lambda b: b.x0)
    overlaps = [(a, b) for a, b in zip(boxes, boxes[1:]) if a.x1 > b.x0]
    scale = ax.get_xscale()
    plt.close(fig)
    return scale, len(boxes), overlaps


scale, labels, overlaps = placed([0, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1, 1])
assert scale == "symlog", scale
assert labels == 7 and not overlaps, (labels, overlaps)
assert placed([4, 8, 16, 32, 64])[0] == "log"
assert placed([0.5, 1, 2])[0] == "linear"
assert placed([0, 1, 2])[0] == "linear"
print("sweep axis: ok")
