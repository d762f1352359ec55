"""bvhlab from Python: scenes, builders, trees and their evaluation over numpy arrays.

Every function calls the same C++ code as the bvhlab command, so a result here is the
result the CLI gives for the same input (docs/python.md has the reference and an
example). Bad input raises ValueError with the CLI's one-line message; a failed run or
a broken invariant raises RuntimeError. Every path may be a str or a pathlib.Path.
"""

import io
import numbers
import os

from . import _bvhlab
from ._bvhlab import EMPTY_SLOT, Scene, Tree, WideTree

__all__ = ["Scene", "Tree", "WideTree", "EMPTY_SLOT", "Evaluation", "scene", "scene_from_arrays", "build", "read_tree", "evaluate",
           "builders", "load_results"]


def _text(value, name, optional=False):
    """A text argument as the C++ side takes it. Anything else is a one-line TypeError
    naming the argument (pybind11's own would print the whole signature)."""
    if isinstance(value, str) or (optional and value is None):
        return value
    raise TypeError(f"{name}: expected a string{' or None' if optional else ''}, got {type(value).__name__}")


def _flag(value, name):
    """A true/false argument: a bool (numpy's too) or the integer 0 or 1; never a text, or
    another number, read as one."""
    if isinstance(value, bool) or type(value).__name__ == "bool_" or (isinstance(value, numbers.Integral) and
                                                                      value in (0, 1)):
        return bool(value)
    raise TypeError(f"{name}: expected True or False, got {type(value).__name__}")


def _object(value, cls, name, how):
    """A Scene or Tree argument; None is left to the C++ side, which says it is None."""
    if value is None or isinstance(value, cls):
        return value
    raise TypeError(f"{name}: expected a bvhlab.{cls.__name__} ({how}), got {type(value).__name__}")


def _scene(value, name="scene"):
    return _object(value, Scene, name, "bvhlab.scene() or bvhlab.scene_from_arrays() makes one")


def _tree(value):
    return _object(value, Tree, "tree", "bvhlab.build() or bvhlab.read_tree() makes one")


def scene(name, quiet=True):
    """Loads any scene argument the CLI takes: a mesh file, cgal:NAME, proc:NAME[:k=v,...],
    with modifiers (@subdiv=K, @lod=R). quiet=False lets the loader's warnings reach stderr."""
    return _bvhlab.scene(os.fspath(name), _flag(quiet, "quiet"))


def scene_from_arrays(vertices, triangles, name="arrays"):
    """A scene from an N x 3 vertex array (float32, float64 or integers, either byte order;
    stored as float32, as every scene is) and an M x 3 array of vertex indices (int32, int64, uint32
    or uint64). Triangles with a non-finite vertex are kept and marked excluded, as the
    file loaders do."""
    return _bvhlab.scene_from_arrays(vertices, triangles, _text(name, "name"))


def build(scene, pipeline, threads=0, layout=None, refit_to=None):
    """Builds PIPELINE (as --builder takes it, e.g. "binned_sah:bins=16+treelet") on scene
    with threads threads (0: every core; at most 1024, as --threads). layout ("bvh4", "bvh8[:...]", "embree4",
    "embree8[:...]"; None: "bvh2") is what evaluate() then traverses by default; the
    collapsed tree's statistics are tree.layout_stats. refit_to: the target scene of a
    pipeline with a refit pass. tree.result is the dict `bvhlab build --json` writes."""
    return _bvhlab.build(_scene(scene), _text(pipeline, "pipeline"), threads, _text(layout, "layout", True),
                         _scene(refit_to, "refit_to"))


def read_tree(path, scene):
    """Reads a .bvh tree file written for scene (its triangle count and hash must match)."""
    return _bvhlab.read_tree(os.fspath(path), _scene(scene))


# Columns of hex digits that pandas would read as numbers when no letter is among them.
TEXT_COLUMNS = ("tool.git_commit", "scene.hash", "experiment.id")


class Evaluation(dict):
    """The result dict of `bvhlab eval --json`, plus .counts: per ray set, the per-ray
    counters as read-only uint32 arrays {"node_tests", "tri_tests", "node_visits",
    "total_tests"} (total_tests = node_tests + tri_tests, the heatmaps' total), in ray
    order (primary: row-major from the top-left pixel, so reshape(width, width) is an
    image). A scene with no included triangles has no rays: every array is empty."""

    def __init__(self, result, counts):
        super().__init__(result)
        for c in counts.values():
            # uint32 + uint32 stays uint32, as the heatmap writer's sum of the same counters.
            total = c["node_tests"] + c["tri_tests"]
            total.setflags(write=False)
            c["total_tests"] = total
        self.counts = counts


def evaluate(scene, tree, rays=("primary", "diffuse"), width=256, threads=0, embree_native=True, epo=False,
             exact_rays=_bvhlab.default_exact_rays, camera="framed", layout=None, kernel="", ct=None, ci=None,
             debug_out="", heatmap_dir=None, quiet=False):
    """Traces ray sets (a list, or comma-separated text as --rays takes it) through tree,
    as `bvhlab eval` does with the same options: width primary rays per side, Embree's
    native BVH beside it unless embree_native=False, EPO when epo, exact_rays rays per set
    checked exactly, layout defaulting to the tree's own (build(..., layout=...)),
    kernel "" for the fastest this CPU runs, ct/ci defaulting to the pipeline's (1 and 1
    for a tree read from a file). width, threads, exact_rays, ct and ci are checked
    against the ranges of --width, --threads, --exact-rays, --ct and --ci. heatmap_dir:
    write the primary rays' heatmaps there, as --heatmap does (adds primary to rays).
    quiet: no warnings about rays that disagree with the reference on stderr (the
    result still counts them). Returns an Evaluation."""
    if not isinstance(rays, str):
        if not hasattr(rays, "__iter__"):
            raise TypeError(f"rays: expected a list of ray set names or comma-separated text, got {type(rays).__name__}")
        rays = [_text(r, "rays[]") for r in rays]
    result, counts = _bvhlab.evaluate(_scene(scene), _tree(tree), rays, width, threads,
                                      _flag(embree_native, "embree_native"), _flag(epo, "epo"), exact_rays,
                                      _text(camera, "camera"), _text(layout, "layout", True),
                                      _text(kernel, "kernel"), ct, ci, os.fspath(debug_out),
                                      "" if heatmap_dir is None else os.fspath(heatmap_dir), _flag(quiet, "quiet"))
    return Evaluation(result, counts)


def _wide(self, layout=None, threads=0):
    """The tree in a wide layout (bvh4, bvh8[:...], embree4, embree8[:...]; None: the tree's
    own layout), as evaluate() traverses it: a WideTree with .nodes, .refs, .width, .pack
    and .stats (docs/python.md)."""
    return self._wide(_text(layout, "layout", True), threads)


_wide.__name__, _wide.__qualname__ = "wide", "Tree.wide"
Tree.wide = _wide


def builders():
    """Every builder and pass with its parameters, and the layouts: `bvhlab builders --json`."""
    return _bvhlab.builders()


def load_results(path):
    """A pandas DataFrame of a run directory's results.json (or of that file, or of one
    result written by build/eval --json): one row per result, the columns of results.csv,
    flattened by the same C++ code that writes results.csv."""
    import pandas

    text = _bvhlab.results_csv(os.fspath(path))
    if text.strip() == "":
        return pandas.DataFrame()
    # The call docs/experiments.md gives for results.csv: only an empty cell is missing,
    # floats bit for bit, and the hex columns stay text.
    return pandas.read_csv(io.StringIO(text), keep_default_na=False, na_values=[""], float_precision="round_trip",
                           dtype={c: str for c in TEXT_COLUMNS})
