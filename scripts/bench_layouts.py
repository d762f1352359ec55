#!/usr/bin/python3
"""Trace speed of every layout against Embree's accelerators, side by side.

One process per scene and round (--rounds, at least 3 for a benchmark): each builds the
scene's tree once (--pipeline, default binned_sah), then evaluates it in every layout of
--layouts on the same rays, Embree's default BVH and its --embree-accel accelerators
being timed in the same process on the same rays. Prints, per scene, ray set and
tracer, the median over rounds of each round's median Mrays/s on one thread and on all,
with min and max, and the memory each holds; writes everything to OUT/bench.json and,
with --chart, a chart per scene of memory (x) against Mrays/s (y).

  PYTHONPATH=build/release/python /usr/bin/python3 scripts/bench_layouts.py OUT \\
      --scene cgal:refined_elephant@subdiv=2 --scene "sponza.obj eye=..."

A scene may carry its camera after a space (the eval --camera syntax):
--scene "sponza.obj eye=-13,3,0,target=13,4,0,fov=70". Machine and CPU
flags are recorded in bench.json.
"""
import argparse
import json
import os
import platform
import statistics
import subprocess
import sys


def cpu_flags():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("flags"):
                    have = set(line.split(":", 1)[1].split())
                    return [x for x in ("sse4_1", "avx2", "fma", "avx512f", "avx512bw", "avx512vl") if x in have]
    except OSError:
        pass
    return []


def one_round(args, scene_arg, camera, out_file):
    """Runs in a child process: one round of one scene."""
    import bvhlab
    scene = bvhlab.scene(scene_arg)
    tree = bvhlab.build(scene, args.pipeline, threads=args.threads)
    rows = {"triangles": scene.included_count, "layouts": {}, "embree": {}}
    rays = args.rays
    for k, layout in enumerate(args.layouts):
        first = k == 0
        opts = dict(rays=rays, layout=layout, threads=args.threads, trace_runs=args.trace_runs, exact_rays=0,
                    embree_native=first, quiet=True, width=args.width)
        if camera:
            opts["camera"] = camera
        if first and args.embree_accel:
            opts["embree_accel"] = args.embree_accel
        ev = evaluate_quiet(bvhlab, scene, tree, opts)
        lay = ev["layout"]
        rows["layouts"][layout] = {
            "memory_bytes": lay["memory_bytes"], "inner_bytes": lay.get("inner_bytes"), "leaf_bytes": lay.get("leaf_bytes"),
            "nodes": lay["nodes"], "sah": lay["sah"]["cost"],
            "grid": lay.get("grid"),
            "rays": {s: {"mrays": r["mrays_per_s"], "mrays_all": r["mrays_per_s_all_threads"], "kernel": r["kernel"],
                         "node_visits": r["node_visits"]["mean"], "node_tests": r["node_tests"]["mean"],
                         "tri_tests": r["tri_tests"]["mean"],
                         "grid_only_entries": r.get("grid_only_entries", {}).get("mean"),
                         "hits": r["hits"]} for s, r in ev["rays"].items()}}
        if first:
            nat = ev["embree_native"]
            for e in [nat] + nat.get("accels", []):
                rows["embree"][e["accel"]] = {
                    "memory_bytes": e.get("memory_bytes"), "build_ms": e.get("build_ms"),
                    "rays": {s: {"mrays": r["mrays_per_s"], "mrays_all": r["mrays_per_s_all_threads"], "hits": r["hits"]}
                             for s, r in e["rays"].items()}}
    with open(out_file, "w") as f:
        json.dump(rows, f)


def evaluate_quiet(bvhlab, scene, tree, opts):
    return bvhlab.evaluate(scene, tree, **opts)


def spread(values):
    values = [v for v in values if v is not None]
    if not values:
        return None
    return {"median": statistics.median(values), "min": min(values), "max": max(values)}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out")
    ap.add_argument("--scene", action="append", required=True, help="SCENE, or \"SCENE CAMERA\"")
    ap.add_argument("--layouts", default="bvh4,bvh8,bvh4q,bvh8q,bvh8q:leaf=index")
    ap.add_argument("--embree-accel", default="bvh4.triangle4,qbvh8.triangle4i")
    ap.add_argument("--rays", default="primary,shadow,diffuse")
    ap.add_argument("--pipeline", default="binned_sah")
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--trace-runs", type=int, default=5)
    ap.add_argument("--width", type=int, default=256)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--chart", action="store_true")
    ap.add_argument("--membench", help="bvhlab-membench binary: record the machine's memory latency and bandwidth")
    ap.add_argument("--_round", nargs=3, help=argparse.SUPPRESS)
    args = ap.parse_args()
    args.layouts = args.layouts.split(",")
    if args._round:
        one_round(args, args._round[0], args._round[1], args._round[2])
        return
    os.makedirs(args.out, exist_ok=True)
    machine = {"cpu_flags": cpu_flags(), "platform": platform.platform(), "cpus": os.cpu_count()}
    if args.membench:
        machine["memory"] = json.loads(subprocess.run([args.membench, "--mib", "512"], check=True,
                                                      capture_output=True, text=True).stdout)
        print("memory: latency %.0f ns, read %.1f GB/s, copy %.1f GB/s (one thread; bvhlab-membench)"
              % (machine["memory"]["latency_ns"]["median"], machine["memory"]["read_gb_per_s"]["median"],
                 machine["memory"]["copy_gb_per_s"]["median"]))
    result = {"machine": machine,
              "pipeline": args.pipeline, "rays": args.rays, "trace_runs": args.trace_runs, "scenes": {}}
    for item in args.scene:
        scene_arg, _, camera = item.partition(" ")
        rounds = []
        for r in range(args.rounds):
            f = os.path.join(args.out, "round_%s_%d.json" % (os.path.basename(scene_arg).replace(":", "_"), r))
            cmd = [sys.executable, os.path.abspath(__file__), args.out, "--scene", item, "--layouts", ",".join(args.layouts),
                   "--embree-accel", args.embree_accel, "--rays", args.rays, "--pipeline", args.pipeline,
                   "--threads", str(args.threads), "--trace-runs", str(args.trace_runs), "--width", str(args.width),
                   "--_round", scene_arg, camera, f]
            subprocess.run(cmd, check=True)
            with open(f) as fh:
                rounds.append(json.load(fh))
        sets = args.rays.split(",")
        table = {"triangles": rounds[0]["triangles"], "tracers": {}}
        for kind in ("layouts", "embree"):
            for name in rounds[0][kind]:
                e0 = rounds[0][kind][name]
                row = {"kind": "bvhlab" if kind == "layouts" else "embree", "memory_bytes": e0["memory_bytes"],
                       "inner_bytes": e0.get("inner_bytes"), "rays": {}}
                for s in sets:
                    row["rays"][s] = {
                        "mrays": spread([rd[kind][name]["rays"][s]["mrays"] for rd in rounds]),
                        "mrays_all": spread([rd[kind][name]["rays"][s]["mrays_all"] for rd in rounds])}
                    for k in ("node_visits", "node_tests", "tri_tests", "grid_only_entries", "kernel"):
                        if k in e0["rays"][s]:
                            row["rays"][s][k] = e0["rays"][s][k]
                table["tracers"][("embree " if kind == "embree" else "") + name] = row
        result["scenes"][scene_arg] = table
        print_table(scene_arg, table, sets)
    with open(os.path.join(args.out, "bench.json"), "w") as f:
        json.dump(result, f, indent=1)
    if args.chart:
        chart(result, args.out, sets)


def print_table(scene, table, sets):
    print("\n%s (%d triangles): Mrays/s, 1 thread, median [min-max] over rounds; x: / Embree default"
          % (scene, table["triangles"]))
    base = table["tracers"].get("embree default")
    print("%-22s %9s  " % ("tracer", "MiB") + "  ".join("%-26s" % s for s in sets))
    for name, row in table["tracers"].items():
        cells = []
        for s in sets:
            m = row["rays"][s]["mrays"]
            ratio = ""
            if base and base["rays"][s]["mrays"]:
                ratio = " %.2fx" % (m["median"] / base["rays"][s]["mrays"]["median"])
            cells.append("%-26s" % ("%.2f [%.2f-%.2f]%s" % (m["median"], m["min"], m["max"], ratio)))
        mem = row["memory_bytes"] or 0
        print("%-22s %9.1f  " % (name, mem / 2**20) + "  ".join(cells))


def chart(result, out, sets):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    flags = ", ".join(result["machine"]["cpu_flags"])
    for scene, table in result["scenes"].items():
        fig, axes = plt.subplots(1, len(sets), figsize=(5 * len(sets), 4.2), constrained_layout=True)
        for ax, s in zip(axes if len(sets) > 1 else [axes], sets):
            labels = []  # points that coincide (Embree's default is one of its accelerators) share a label
            for name, row in table["tracers"].items():
                m = row["rays"][s]["mrays"]
                x = (row["memory_bytes"] or 0) / 2**20
                marker = "s" if row["kind"] == "embree" else "o"
                ax.errorbar([x], [m["median"]], yerr=[[m["median"] - m["min"]], [m["max"] - m["median"]]], fmt=marker,
                            capsize=3)
                text = name.replace("embree ", "E:")
                for lab in labels:
                    if abs(lab[0] - x) <= 0.01 * max(x, 1e-9) and abs(lab[1] - m["median"]) <= 0.03 * m["median"]:
                        lab[2] += " = " + text
                        break
                else:
                    labels.append([x, m["median"], text])
            for x, y, text in labels:
                ax.annotate(text, (x, y), textcoords="offset points", xytext=(4, 4), fontsize=7)
            ax.set_xlabel("memory (MiB): nodes and leaves; Embree: its allocations")
            ax.set_ylabel("Mrays/s, 1 thread (median, min-max)")
            ax.set_title("%s rays" % s)
            ax.grid(alpha=0.3)
        fig.suptitle("%s (%d triangles), %s; CPU %s" % (os.path.basename(scene), table["triangles"], result["pipeline"],
                                                        flags), fontsize=9)
        name = os.path.basename(scene).replace(":", "_").replace("@", "_").replace("=", "")
        fig.savefig(os.path.join(out, "memory_vs_speed_%s.png" % name), dpi=110)
        plt.close(fig)


if __name__ == "__main__":
    main()
