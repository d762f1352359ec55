#!/usr/bin/env bash
# `make install`'s layout, in a scratch prefix: the binary, the chart scripts it and the
# Python module find there, and the package bvhlab that Debian's /usr/bin/python3
# imports from PREFIX/lib/python3.X/dist-packages (on its own sys.path for /usr/local).
set -euo pipefail
build=$1 scratch=$2
rm -rf "$scratch"
cmake --install "$build" --prefix "$scratch" > /dev/null
rel=$(/usr/bin/python3 -c 'import sys; print("lib/python%d.%d/dist-packages" % sys.version_info[:2])')
fail() { echo "install test: $*" >&2; exit 1; }
[ -x "$scratch/bin/bvhlab" ] || fail "no $scratch/bin/bvhlab"
[ -f "$scratch/share/bvhlab/plot/plot.py" ] && [ -f "$scratch/share/bvhlab/plot/bvhlab_plot/charts.py" ] ||
  fail "no chart scripts under $scratch/share/bvhlab/plot"
[ -f "$scratch/$rel/bvhlab/__init__.py" ] && ls "$scratch/$rel"/bvhlab/_bvhlab*.so > /dev/null ||
  fail "no package under $scratch/$rel/bvhlab"
/usr/bin/python3 -c "import sys; assert '/usr/local/$rel' in sys.path, sys.path" ||
  fail "/usr/local/$rel is not on /usr/bin/python3's sys.path"
cd "$scratch"  # away from the build and source trees
PYTHONPATH="$scratch/$rel" /usr/bin/python3 - "$scratch" <<'PY'
import sys
import bvhlab
assert bvhlab.__file__.startswith(sys.argv[1]), bvhlab.__file__
t = bvhlab.build(bvhlab.scene("proc:single"), "median")
assert t.check() == [], t.check()
PY
# The binary and the module run the chart scripts make install put beside them, not
# the source tree's: a stand-in there leaves a mark when it runs (eval's heatmap images).
plot_dir="$scratch/share/bvhlab/plot"
printf 'import pathlib, sys\npathlib.Path(__file__).with_name("ran").write_text(" ".join(sys.argv[1:]))\n' > "$plot_dir/plot.py"
"$scratch/bin/bvhlab" build proc:sphere:n=2 --builder median --tree "$scratch/t.bvh" --quiet
"$scratch/bin/bvhlab" eval proc:sphere:n=2 --tree "$scratch/t.bvh" --rays primary --width 16 \
  --heatmap "$scratch/heat_cli" --quiet > /dev/null 2>&1 || true
[ -f "$plot_dir/ran" ] || fail "the installed binary did not run $plot_dir/plot.py"
rm -f "$plot_dir/ran"
PYTHONPATH="$scratch/$rel" /usr/bin/python3 - "$scratch" <<'PY' > /dev/null 2>&1 || true
import sys
import bvhlab
s = bvhlab.scene("proc:sphere:n=2")
bvhlab.evaluate(s, bvhlab.build(s, "median"), rays="primary", width=16, heatmap_dir=sys.argv[1] + "/heat_py")
PY
[ -f "$plot_dir/ran" ] || fail "the installed Python module did not run $plot_dir/plot.py"
echo "install test: ok ($scratch)"
