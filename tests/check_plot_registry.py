"""The plot script reads stage properties and ray sets from the registry, never from a
stage's name (ctest).

usage: /usr/bin/python3 tests/check_plot_registry.py BVHLAB WORKDIR

Runs a small experiment (binned_sah, median and embree_medium; primary and shadow
rays), then plot/plot.py (BVHLAB_PLOT_SCRIPT where set) on its results with
--registry files: `bvhlab builders --json` itself, one whose "ray_sets" put shadow
before primary, and one where no builder is a reference. The Embree result is also
charted without build.embree_call_ms (as results written before that field were):
Embree's then by the registry's `reference` alone, not by its name; without --registry
no stage is, and the refit chart is skipped saying why.
"""
import copy
import json
import os
import shutil
import subprocess
import sys

BVHLAB, WORK = sys.argv[1], sys.argv[2]
HERE = os.path.dirname(os.path.abspath(__file__))
SCRIPT = os.environ.get("BVHLAB_PLOT_SCRIPT") or os.path.join(HERE, "..", "plot", "plot.py")
failures = []


def check(ok, what):
    if not ok:
        failures.append(what)
    return ok


def run(cmd):
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"FAIL: {' '.join(cmd)}: exit {p.returncode}\n{p.stdout}{p.stderr}")
    return p.stdout


def write(name, obj):
    path = os.path.join(WORK, name)
    with open(path, "w") as f:
        json.dump(obj, f)
    return path


def plot(name, results, registry=None):
    """charts.json and stdout of plot/plot.py on results, with registry (a dict) or none."""
    out = os.path.join(WORK, name)
    args = ["/usr/bin/python3", SCRIPT, results, "--out", out, "--machine", "test"]
    if registry is not None:
        args += ["--registry", write(name + ".registry.json", registry)]
    stdout = run(args)
    with open(os.path.join(out, "charts.json")) as f:
        return {c["name"]: c for c in json.load(f)["charts"]}, stdout


def speed_panels(charts):
    c = charts.get("speed_vs_quality_proc_random_n_3000")
    return c["panels"] if check(c is not None, f"no speed_vs_quality chart ({sorted(charts)})") else []


shutil.rmtree(WORK, ignore_errors=True)
os.makedirs(WORK)
experiment = write("exp.json", {"name": "registry", "scenes": ["proc:random:n=3000"],
                                "pipelines": ["binned_sah", "median", "embree_medium"], "threads": [1],
                                "rays": ["primary", "shadow"], "primary_width": 16, "runs": 1})
run([BVHLAB, "run", experiment, "--out", os.path.join(WORK, "run"), "--quiet"])
results_path = os.path.join(WORK, "run", "results.json")
registry = json.loads(run([BVHLAB, "builders", "--json"]))

# As bvhlab plot hands it over: Embree's builder apart, the ray sets in the registry's
# order (or today's where it has none: primary before shadow either way).
panels = speed_panels(plot("as_is", results_path, registry)[0])
check([p["ylabel"].split(" per ")[-1] for p in panels[1:]] == ["primary ray (measured mean)", "shadow ray (measured mean)"],
      f"ray set panels not primary, shadow: {[p['ylabel'] for p in panels]}")
check(panels and "Embree rtcBuildBVH" in panels[0]["series"], "embree_medium not drawn as Embree's")

# The registry's "ray_sets" order the panels and the metric rows.
reordered = dict(registry, ray_sets=[
    {"name": "primary", "query": "closest", "needs_primary_hits": False, "uses_camera": True, "order": 1},
    {"name": "shadow", "query": "any", "needs_primary_hits": True, "uses_camera": False, "order": 0}])
charts, _ = plot("reordered", results_path, reordered)
panels = speed_panels(charts)
check([p["ylabel"] for p in panels[1:]] == ["node + triangle tests per shadow ray (measured mean)",
                                            "node + triangle tests per primary ray (measured mean)"],
      f"ray_sets order (shadow 0, primary 1) not followed: {[p['ylabel'] for p in panels]}")
metric = charts.get("metric_vs_measurement")
if check(metric is not None, "no metric_vs_measurement chart"):
    check("shadow" in metric["panels"][0]["title"], f"metric rows not shadow first: {metric['panels'][0]['title']}")

# Results without build.embree_call_ms are Embree's by the registry's reference alone.
with open(results_path) as f:
    old = json.load(f)
for r in old["results"]:
    r["build"].pop("embree_call_ms", None)
old_path = write("old_results.json", old)
panels = speed_panels(plot("reference", old_path, registry)[0])
check(panels and "Embree rtcBuildBVH" in panels[0]["series"], "without embree_call_ms: reference not read")
no_reference = copy.deepcopy(registry)
for e in no_reference["stages"]:
    e["reference"] = False
panels = speed_panels(plot("no_reference", old_path, no_reference)[0])
check(panels and "Embree rtcBuildBVH" not in panels[0]["series"],
      "a builder the registry calls no reference is drawn as Embree's (by its name?)")
panels = speed_panels(plot("no_registry", old_path)[0])
check(panels and "Embree rtcBuildBVH" not in panels[0]["series"], "without --registry a stage is told by its name")

# Without --registry no pass is known to move a tree: the refit chart says so.
animation = write("anim.json", {"name": "anim", "animation": {"scene": "proc:sphere:n=2", "frames": 2},
                                "pipelines": ["median", "median+refit"], "threads": [1], "runs": 1})
run([BVHLAB, "run", animation, "--out", os.path.join(WORK, "anim"), "--quiet"])
anim_results = os.path.join(WORK, "anim", "results.json")
check("refit" in plot("refit", anim_results, registry)[0], "no refit chart with the registry")
charts, stdout = plot("refit_no_registry", anim_results)
check("refit" not in charts and "skipped refit: no --registry" in stdout,
      f"refit without --registry: not skipped saying why ({stdout})")

if failures:
    print("\n".join(f"FAIL: {f}" for f in failures))
    sys.exit(1)
print("plot registry: every check passed")
