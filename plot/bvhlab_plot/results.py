"""What a bvhlab result holds, for the charts: its build time and stages, its ray sets,
its layout, and what the registry says of its stages.

The stage properties come from the registry (`bvhlab builders --json`, which `bvhlab
plot` writes to a file and hands over as --registry FILE), never from a stage's name:
  reference           a builder of another library (Embree's): drawn apart (red
                      squares, dashed advice lines);
  needs_target_scene  a pass that moves a tree to another scene (refit): the refit
                      chart compares a pipeline with it against the same pipeline
                      without it;
  ray_sets            the ray sets in the order their panels and rows are drawn.
Without --registry (the script run by hand), no stage is known: no builder is
another library's (a result still is where it carries build.embree_call_ms, which only
Embree's builders write), no pass moves a tree (the refit chart is skipped, saying
so), and the ray sets are in DEFAULT_RAY_ORDER. Pass `--registry` the output of
`bvhlab builders --json` for what `bvhlab plot` draws.
"""
import json
import re

from .common import fail, read_json

# The ray sets' order where the registry lists none (a bvhlab from before its ray-set
# table): the order the plot script kept before the registry had one.
DEFAULT_RAY_ORDER = ["primary", "diffuse", "shadow", "ao", "random"]

# None where no --registry was given; else {"reference": {builder names},
# "target_passes": [pass names], "ray_order": [ray set names]}.
REGISTRY = None


def load_registry(path):
    """Reads --registry FILE (bvhlab.builders/1): the stages' properties and, where it
    has them, the ray sets with their order."""
    global REGISTRY
    if not path:
        return
    data = read_json(path)
    stages = data.get("stages") if isinstance(data, dict) else None
    if not isinstance(stages, list):
        fail(f"{path}: not a bvhlab.builders/1 file (no \"stages\"; bvhlab builders --json writes one)")
    ray_sets = data.get("ray_sets")
    REGISTRY = {
        "reference": {e["name"] for e in stages if e.get("reference")},
        "target_passes": [e["name"] for e in stages if e.get("kind") == "pass" and e.get("needs_target_scene")],
        "ray_order": [s["name"] for s in sorted(ray_sets, key=lambda s: (s.get("order", 0), s["name"]))]
        if isinstance(ray_sets, list) else DEFAULT_RAY_ORDER,
    }


def target_passes():
    """The passes that move a tree to another scene (refit), by the registry."""
    return REGISTRY["target_passes"] if REGISTRY else []


def ray_order():
    return REGISTRY["ray_order"] if REGISTRY else DEFAULT_RAY_ORDER


def is_reference_builder(name):
    """A builder of another library (Embree's), by the registry."""
    return bool(REGISTRY) and name in REGISTRY["reference"]


# ---------------------------------------------------------------- build

def measured(r):
    """A result with a timed build (not a failed configuration, not a tree file read by eval)."""
    b = r.get("build") or {}
    return not r.get("error") and "time_ms" in b and b.get("runs", 1) > 0


def is_reference(r):
    """A build by another library's builder (Embree's): its result times the
    rtcBuildBVH call (build.embree_call_ms). Results written before that field existed
    are told by the registry's `reference`."""
    return "embree_call_ms" in (r.get("build") or {}) or is_reference_builder(builder_of(r))


def builder_of(r):
    return (r.get("config") or {}).get("builder") or builder_of_pipeline(r["pipeline"])


def builder_of_pipeline(text):
    """The builder of a pipeline as written: "binned_sah:bins=8+treelet" -> "binned_sah"."""
    return text.split("+")[0].split(":")[0]


def cost_range(r):
    """What a builder costs, {median, min, max} ms: an Embree builder's rtcBuildBVH call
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


def target_stage_re():
    names = "|".join(re.escape(n) for n in target_passes()) or "(?!)"
    return re.compile(r"\+(?:" + names + r")(?=[:+]|$)(:[^+]*)?")


def without_refit(r):
    """The pipeline that rebuilds what r refits: r's pipeline without its refit stage."""
    return target_stage_re().sub("", r["pipeline"])


def same_without_refit(r, rb):
    """rb is r's pipeline less the refit stage: by config where both have it, else by name."""
    if r.get("config") and rb.get("config"):
        a = dict(r["config"], passes=[p for p in passes_of(r) if p.get("pass") not in target_passes()])
        return a == rb["config"]
    return rb["pipeline"] == without_refit(r)


# ---------------------------------------------------------------- rays

def ray_stats(r, set_name):
    s = (r.get("rays") or {}).get(set_name)
    return s if s and s.get("count", 0) > 0 else None


def ray_sets(rs):
    """The ray sets traced in any of rs, in the registry's order then by name."""
    order = ray_order()
    names = {k for r in rs for k in (r.get("rays") or {}) if ray_stats(r, k)}
    return [n for n in order if n in names] + sorted(names - set(order))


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


# ---------------------------------------------------------------- layouts

def layout_width(r):
    """The width of what r's rays traversed; results without a layout block traced the
    binary tree."""
    return (r.get("layout") or {}).get("width", 2)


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
