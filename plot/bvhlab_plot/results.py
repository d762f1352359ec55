"""What a bvhlab result holds, for the charts: its build time and stages, its ray sets,
its layout, and what the registry says of its stages.
"""
import json
import re

RAY_ORDER = ["primary", "diffuse", "shadow", "ao", "random"]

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


# ---------------------------------------------------------------- build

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


# ---------------------------------------------------------------- rays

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
