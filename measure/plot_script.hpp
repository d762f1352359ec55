// Starting the plot script (plot/plot.py, the entry of the Python package
// plot/bvhlab_plot), shared by `bvhlab plot` (the charts) and `bvhlab eval --heatmap`
// (one PNG per heatmap), so that both find the same script and interpreter.
#pragma once

#include <string>
#include <vector>

namespace bvhlab {

// Runs the plot script with `args` and returns its exit code. The script is
// BVHLAB_PLOT_SCRIPT, else the source tree's plot/plot.py; the interpreter
// BVHLAB_PYTHON, else /usr/bin/python3 (the one Debian's matplotlib and numpy belong
// to; the first python3 on PATH may be another). The script prints its own one-line
// error and exits 2 on bad input. Throws InputError when it cannot be started,
// RunFailed when it was killed.
int run_plot_script(const std::vector<std::string>& args);

}  // namespace bvhlab
