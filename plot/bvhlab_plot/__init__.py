"""bvhlab_plot: the charts of `bvhlab plot` and the heatmap PNGs of `bvhlab eval
--heatmap`, started through ../plot.py (experiments/plot_script.cpp runs it with
Debian's /usr/bin/python3 and matplotlib).

  common          the one-line refusal (exit 2), lazy imports, JSON, small helpers
  inputs          the input files, told by their schema
  results         what a result holds, and the registry's stage properties and ray sets
  heatmaps        heatmap files, their groups and the --diff names, checked before drawing
  figures         Output (PNG, SVG, charts.json), panel grids, legends, log axes
  labels          point labels placed clear of markers and each other
  charts          the results and advice charts
  heatmap_charts  the heatmap figures

common, inputs, results and heatmaps load without matplotlib, so that a bad input is
refused before it loads; the others import it, and are imported after
common.import_matplotlib().
"""
