"""What every part of the plot package uses: the one-line refusal, the lazy imports of
numpy and matplotlib, reading a JSON file, and small helpers on names and lists.

Nothing here imports matplotlib at load time: the inputs are read and checked first, so
that a bad input is refused without the second matplotlib takes to load.
"""
import json
import sys


def fail(msg):
    print(f"bvhlab plot: error: {msg}", file=sys.stderr)
    sys.exit(2)


def import_matplotlib():
    """Loaded once the inputs are checked; the drawing modules (figures, labels, charts,
    heatmap_charts) import matplotlib themselves and are imported after this, so that a
    missing matplotlib is this one line, not a traceback."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        matplotlib.rcParams["axes.formatter.useoffset"] = False  # ticks as the values, not "+4.08e1"
        import matplotlib.pyplot  # noqa: F401 (the drawing modules' import, checked here)
    except ImportError:
        fail("matplotlib is not installed for /usr/bin/python3 (apt-get install python3-matplotlib)")


def import_numpy():
    """numpy, loaded where heatmaps are read."""
    try:
        import numpy
    except ImportError:
        fail("numpy is not installed for /usr/bin/python3 (apt-get install python3-numpy)")
    return numpy


def read_json(path):
    try:
        with open(path) as f:
            return json.load(f)
    except OSError as e:
        fail(f"{path}: {e.strerror}")
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        fail(f"{path}: not valid JSON ({e})")


def safe(s):
    """s as a part of a file name: letters, digits, - and _ kept, anything else _."""
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in s)


def group_by(items, key):
    groups = {}
    for it in items:
        groups.setdefault(key(it), []).append(it)
    return groups


def listed(names, most=6):
    names = sorted(names)
    return ", ".join(names[:most]) + (f" and {len(names) - most} more" if len(names) > most else "")


def threads_text(*counts):
    return ", ".join(map(str, counts)) + (" thread" if counts == (1,) else " threads")
