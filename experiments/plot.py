#!/usr/bin/python3
"""Charts of a bvhlab results file (bvhlab.results/1): `bvhlab plot DIR/results.json --out DIR`.

Draws, for the data the results hold (a chart without data is skipped and said so):
  1. speed_vs_quality_<scene>: build time (log x) against SAH and against measured
     node+triangle tests per ray, one point per pipeline, Embree's builders marked,
     the Pareto front drawn;
  2. scaling: build time and Mtris/s against triangle count (log-log) per builder,
     and build time against thread count;
  3. refit: SAH of the refitted tree / SAH of a rebuild on each frame, and the build
     time the refit saves, over the frames of an animation experiment;
  4. metric_vs_measurement: SAH and EPO against measured traversal time per ray, with
     R^2 and Kendall tau on the chart and in metric_summary.json;
  5. lod_tradeoff_<scene>: for @lod=R scenes, the error (scene.lod: Hausdorff / bbox
     diagonal, and the image-space difference of primary hits) against build time and
     against trace time per ray, one line per pipeline through the levels.
A `bvhlab advise --json` file (bvhlab.advice/1) gives one chart instead:
  advice_<scene>: predicted total time (build + N x per-ray) against the ray count
     N per pipeline, the asked N and the crossovers marked.
PNG and SVG each. Uses only Debian's matplotlib (python3-matplotlib).
"""
import argparse
import json
import math
import os
import sys


def fail(msg):
    print(f"bvhlab plot: error: {msg}", file=sys.stderr)
    sys.exit(2)


try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    fail("matplotlib is not installed for /usr/bin/python3 (apt-get install python3-matplotlib)")

RAY_ORDER = ["primary", "diffuse", "shadow", "ao", "random"]


def is_embree(p):
    return p.startswith("embree")


def cost_ms(r):
    """What a builder costs: an embree_* stage's rtcBuildBVH call alone (a user of
    Embree traces Embree's own nodes; the conversion to bvhlab's format is ours), else
    the whole build."""
    b = r["build"]
    return (b.get("embree_call_ms") or b["time_ms"])["median"]


TIME_LABEL = "build time, median (ms; embree_*: the rtcBuildBVH call alone)"


def is_animation(r):
    """Frames of an animation experiment: charted by chart_refit, not per frame."""
    name = r["scene"]["name"]
    return bool(r.get("experiment", {}).get("refit_to")) or "@twist=" in name or "@wave=" in name


def stage_ms(r, stage):
    for s in r["build"].get("stages", []):
        if s["stage"] == stage:
            return s["time_ms"]["median"]
    return None


def builder_of(p):
    return p.split("+")[0].split(":")[0]


def pareto(points):
    """Lower-left front: no other point is both faster and better."""
    front, best = [], math.inf
    for x, y in sorted(points):
        if y < best:
            front.append((x, y))
            best = y
    return front


def save(fig, out, name, written):
    for ext in ("png", "svg"):
        path = os.path.join(out, f"{name}.{ext}")
        fig.savefig(path, dpi=110, bbox_inches="tight")
        written.append(path)
    plt.close(fig)


def first_rays(r):
    rays = r.get("rays") or {}
    for name in RAY_ORDER:
        if name in rays and rays[name].get("count", 0) > 0:
            return name, rays[name]
    return None, None


def safe(s):
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in s)


def chart_speed_quality(results, out, machine, written):
    scenes = {}
    for r in results:
        if r.get("error") or "sah" not in r or is_animation(r):
            continue
        scenes.setdefault((r["scene"]["name"], r["build"]["threads"]), []).append(r)
    multi_threads = len({t for _, t in scenes}) > 1
    for (scene, threads), rs in scenes.items():
        set_name, _ = first_rays(rs[0])
        ncols = 2 if set_name else 1
        fig, axes = plt.subplots(1, ncols, figsize=(7 * ncols, 5.2), squeeze=False)
        panels = [("SAH cost (ct=%g, ci=%g)" % (rs[0]["sah"]["ct"], rs[0]["sah"]["ci"]),
                   lambda r: r["sah"]["cost"])]
        if set_name:
            panels.append((f"measured node + triangle tests per {set_name} ray",
                           lambda r: (first_rays(r)[1]["node_tests"]["mean"] + first_rays(r)[1]["tri_tests"]["mean"])
                           if first_rays(r)[1] else None))
        for ax, (ylabel, fy) in zip(axes[0], panels):
            pts = []
            for r in rs:
                x, y = cost_ms(r), fy(r)
                if y is None or x <= 0:
                    continue
                pts.append((x, y))
                emb = is_embree(r["pipeline"])
                ax.scatter([x], [y], marker="s" if emb else "o", s=46,
                           color="tab:red" if emb else "tab:blue", zorder=3)
                ax.annotate(r["pipeline"], (x, y), textcoords="offset points", xytext=(4, 4), fontsize=7)
            if pts:
                f = pareto(pts)
                ax.plot([p[0] for p in f], [p[1] for p in f], "--", color="gray", lw=1, label="Pareto front", zorder=2)
            # Embree's production BVH (rtcCommitScene), when the results timed it.
            native = next((r["embree_native"] for r in rs if "build_time_ms" in r.get("embree_native", {})), None)
            if native:
                for q, ls in [(native, ":")] + [(o, "-.") for o in native.get("other", []) if "build_time_ms" in o]:
                    ax.axvline(q["build_time_ms"]["median"], color="tab:red", ls=ls, lw=1,
                               label=f"Embree native build ({q['quality']})")
            ax.set_xscale("log")
            ax.set_xlabel(TIME_LABEL.replace("median (ms;", "median (ms, log scale;"))
            ax.set_ylabel(ylabel)
            ax.grid(True, which="both", alpha=0.3)
            ax.scatter([], [], marker="s", color="tab:red", label="Embree rtcBuildBVH")
            ax.scatter([], [], marker="o", color="tab:blue", label="bvhlab builders")
            ax.legend(fontsize=8, loc="upper right")
        tri = rs[0]["scene"]["triangles"]
        fig.suptitle(f"Speed vs quality: {scene} ({tri:,} triangles), {rs[0]['build']['threads']} threads\n{machine}",
                     fontsize=10)
        suffix = f"_t{threads}" if multi_threads else ""
        save(fig, out, f"speed_vs_quality_{safe(scene)}{suffix}", written)


def chart_scaling(results, out, machine, written):
    ok = [r for r in results if not r.get("error") and "build" in r and not is_animation(r)]
    by_builder = {}
    for r in ok:
        by_builder.setdefault(r["pipeline"], []).append(r)
    sizes = {r["scene"]["triangles"] for r in ok}
    threads = {r["build"]["threads"] for r in ok}
    if len(sizes) < 2 and len(threads) < 2:
        return "scaling: needs several scene sizes or thread counts"
    fig, axes = plt.subplots(1, 3, figsize=(18, 5.2))
    for p, rs in sorted(by_builder.items()):
        style = dict(marker="s" if is_embree(p) else "o", ls="-", lw=1, ms=4)
        max_t = max(r["build"]["threads"] for r in rs)
        pts = sorted((r["scene"]["triangles"], cost_ms(r)) for r in rs
                     if r["build"]["threads"] == max_t and r["scene"]["triangles"] > 0)
        if len(pts) >= 2:
            axes[0].plot([a for a, _ in pts], [b for _, b in pts], label=p, **style)
            axes[1].plot([a for a, _ in pts], [a / b / 1e3 for a, b in pts], label=p, **style)
        big = max(r["scene"]["triangles"] for r in rs)
        tp = sorted((r["build"]["threads"], cost_ms(r)) for r in rs if r["scene"]["triangles"] == big)
        if len(tp) >= 2:
            axes[2].plot([a for a, _ in tp], [b for _, b in tp], label=p, **style)
    axes[0].set(xscale="log", yscale="log", xlabel="triangles", ylabel=TIME_LABEL,
                title="build time vs scene size (most threads)")
    axes[1].set(xscale="log", yscale="log", xlabel="triangles", ylabel="Mtris/s", title="build throughput")
    axes[2].set(xlabel="threads", ylabel=TIME_LABEL, title="build time vs threads (largest scene)")
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    fig.suptitle(f"Scaling\n{machine}", fontsize=10)
    save(fig, out, "scaling", written)
    return None


def chart_refit(results, out, machine, written):
    refits = [r for r in results if r.get("experiment", {}).get("refit_to") and not r.get("error")]
    if not refits:
        return "refit: no animation results"
    rebuilds = {}
    for r in results:
        if not r.get("error") and "@" in r["scene"]["name"] and not r.get("experiment", {}).get("refit_to"):
            rebuilds.setdefault(r["scene"]["name"], []).append(r)
    fig, axes = plt.subplots(1, 2, figsize=(13, 5))
    series = {}
    for r in refits:
        frame = r["experiment"]["refit_to"]
        base = r["pipeline"].split("+refit")[0]
        cands = [b for b in rebuilds.get(frame, []) if b["pipeline"] == base] or rebuilds.get(frame, [])
        if not cands:
            continue
        rb = cands[0]
        amp = float(frame.rsplit("=", 1)[1])
        # The refit pipeline's own time includes its frame-0 build; what an animation
        # pays per frame is the refit stage alone.
        refit_ms = stage_ms(r, "refit")
        if refit_ms is None:
            continue
        series.setdefault(r["pipeline"], []).append(
            (amp, r["sah"]["cost"] / rb["sah"]["cost"], rb["build"]["time_ms"]["median"] - refit_ms))
    if not series:
        plt.close(fig)
        return "refit: no rebuilds to compare with"
    for p, pts in series.items():
        pts.sort()
        axes[0].plot([a for a, _, _ in pts], [q for _, q, _ in pts], marker="o", label=p)
        axes[1].plot([a for a, _, _ in pts], [s for _, _, s in pts], marker="o", label=p)
    axes[0].axhline(1.0, color="gray", lw=0.8)
    axes[0].set(xlabel="deformation (frame amplitude)", ylabel="SAH refit / SAH rebuild", title="refit quality loss")
    axes[1].set(xlabel="deformation (frame amplitude)", ylabel="rebuild ms - refit ms (medians)",
                title="time saved per frame by refitting")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    base = refits[0]["scene"]["name"].split("@twist=")[0].split("@wave=")[0]
    fig.suptitle(f"Refit over an animation: {base}\n{machine}", fontsize=10)
    save(fig, out, "refit", written)
    return None


def kendall_tau(xs, ys):
    n, s = len(xs), 0
    for i in range(n):
        for j in range(i + 1, n):
            a = (xs[i] - xs[j]) * (ys[i] - ys[j])
            s += (a > 0) - (a < 0)
    return 2.0 * s / (n * (n - 1)) if n > 1 else float("nan")


def r_squared(xs, ys):
    n = len(xs)
    mx, my = sum(xs) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs)
    syy = sum((y - my) ** 2 for y in ys)
    sxy = sum((x - mx) * (y - my) for x, y in zip(xs, ys))
    return (sxy * sxy / (sxx * syy)) if sxx > 0 and syy > 0 else float("nan")


def chart_metrics(results, out, machine, written):
    pts = []
    for r in results:
        if r.get("error") or r.get("experiment", {}).get("refit_to"):
            continue
        name, rs = first_rays(r)
        if not rs or not rs.get("mrays_per_s"):
            continue
        ns = 1e3 / rs["mrays_per_s"]  # ns per ray
        pts.append((r["scene"]["name"], name, r["pipeline"], r["sah"]["cost"], (r.get("epo") or {}).get("cost"), ns))
    if len(pts) < 3:
        return "metric_vs_measurement: needs at least 3 traced results"
    summary = {"schema": "bvhlab.metric_summary/1", "per_scene": {}}
    metrics = [("SAH", 3)] + ([("EPO", 4)] if any(p[4] is not None for p in pts) else [])
    fig, axes = plt.subplots(1, len(metrics), figsize=(7 * len(metrics), 5.2), squeeze=False)
    scenes = sorted({p[0] for p in pts})
    for ax, (mname, k) in zip(axes[0], metrics):
        lines = []
        for scene in scenes:
            sp = [p for p in pts if p[0] == scene and p[k] is not None]
            if len(sp) < 2:
                continue
            xs, ys = [p[k] for p in sp], [p[5] for p in sp]
            ax.scatter(xs, ys, label=scene, s=30)
            r2, tau = r_squared(xs, ys), kendall_tau(xs, ys)
            summary["per_scene"].setdefault(scene, {})[mname] = {"r2": r2, "kendall_tau": tau, "n": len(sp),
                                                                  "ray_set": sp[0][1]}
            lines.append(f"{scene}: R²={r2:.2f} τ={tau:.2f}")
        ax.set(xlabel=f"{mname} cost", ylabel=f"measured traversal time per ray (ns, 1 thread)",
               title=f"{mname} vs measured time")
        ax.grid(True, alpha=0.3)
        ax.text(0.02, 0.98, "\n".join(lines), transform=ax.transAxes, va="top", fontsize=8,
                bbox=dict(facecolor="white", alpha=0.8, edgecolor="gray"))
        if lines:
            ax.legend(fontsize=7, loc="lower right")
    fig.suptitle(f"Quality metrics against measurement\n{machine}", fontsize=10)
    save(fig, out, "metric_vs_measurement", written)
    with open(os.path.join(out, "metric_summary.json"), "w") as f:
        json.dump(summary, f, indent=2)
    written.append(os.path.join(out, "metric_summary.json"))
    return None


def chart_lod(results, out, machine, written):
    lods = [r for r in results if not r.get("error") and (r.get("scene") or {}).get("lod")]
    if not lods:
        return "lod_tradeoff: no @lod results"
    by_full = {}
    for r in lods:
        by_full.setdefault(r["scene"]["lod"]["full"], []).append(r)
    for full, rs in sorted(by_full.items()):
        set_name, _ = first_rays(rs[0])
        cols = [(TIME_LABEL, cost_ms)]
        if set_name:
            cols.append((f"trace time per {set_name} ray (ns, 1 thread)",
                         lambda r: 1e3 / first_rays(r)[1]["mrays_per_s"] if first_rays(r)[1] and
                         first_rays(r)[1].get("mrays_per_s") else None))
        rows = [("Hausdorff / bbox diagonal", lambda r: r["scene"]["lod"]["hausdorff"]),
                ("primary rays that differ (hit/miss or > %g diag)" %
                 rs[0]["scene"]["lod"]["image_diff"]["tolerance_rel"],
                 lambda r: r["scene"]["lod"]["image_diff"]["fraction"])]
        fig, axes = plt.subplots(len(rows), len(cols), figsize=(7 * len(cols), 4.6 * len(rows)), squeeze=False)
        by_p = {}
        for r in rs:
            by_p.setdefault(r["pipeline"], []).append(r)
        for i, (ylabel, fy) in enumerate(rows):
            for k, (xlabel, fx) in enumerate(cols):
                ax = axes[i][k]
                for p, prs in sorted(by_p.items()):
                    pts = sorted((r["scene"]["lod"]["ratio"], fx(r), fy(r)) for r in prs)
                    pts = [q for q in pts if q[1] is not None]
                    if not pts:
                        continue
                    ax.plot([q[1] for q in pts], [q[2] for q in pts], marker="s" if is_embree(p) else "o",
                            ms=4, lw=1, label=p)
                    for ratio, x, y in pts:
                        ax.annotate(f"{ratio:g}", (x, y), textcoords="offset points", xytext=(3, 3), fontsize=6)
                ax.set_xscale("log")
                ax.set_yscale("symlog", linthresh=1e-4)
                ax.set(xlabel=xlabel, ylabel=ylabel)
                ax.grid(True, which="both", alpha=0.3)
                ax.legend(fontsize=7)
        tri = max(r["scene"]["lod"]["triangles_full"] for r in rs)
        fig.suptitle(f"Level of detail: error vs cost, {full} ({tri:,} triangles at R=1; labels: R)\n{machine}",
                     fontsize=10)
        save(fig, out, f"lod_tradeoff_{safe(full)}", written)
    return None


def chart_advice(data, out, machine, written):
    ranking = data.get("ranking") or []
    if not ranking:
        fail("the advice file has an empty ranking")
    n = max(1, data.get("rays", 1))
    cross = [c["rays"] for c in data.get("crossovers", []) if c.get("rays", 0) > 0]
    lo = max(1.0, min([n] + cross) / 100.0)
    hi = max([n] + cross) * 100.0
    xs = [lo * (hi / lo) ** (i / 200.0) for i in range(201)]
    fig, ax = plt.subplots(figsize=(9, 5.6))
    for e in ranking:
        ys = [e["build_ms"] + x * e["ns_per_ray"] * 1e-6 for x in xs]
        ax.plot(xs, ys, lw=1.4, ls="--" if is_embree(e["pipeline"]) else "-", label=e["pipeline"])
    ax.axvline(n, color="black", lw=0.8, ls=":")
    ax.annotate(f"N = {n:,}", (n, ax.get_ylim()[0]), textcoords="offset points", xytext=(4, 8), fontsize=8)
    by_name = {e["pipeline"]: e for e in ranking}
    for c in data.get("crossovers", []):
        e = by_name.get(c["below"])
        if e and c["rays"] > 0:
            y = e["build_ms"] + c["rays"] * e["ns_per_ray"] * 1e-6
            ax.scatter([c["rays"]], [y], color="black", zorder=4, s=22)
            ax.annotate(f"{c['below']} | {c['above']}\n{c['rays']:.3g} rays", (c["rays"], y),
                        textcoords="offset points", xytext=(5, -18), fontsize=7)
    ax.set(xscale="log", yscale="log", xlabel=f"{data.get('ray_set', 'primary')} rays traced",
           ylabel="predicted total time: build + rays x per-ray (ms)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    scene = (data.get("scene") or {}).get("name", "scene")
    fig.suptitle(f"Which build pays off: {scene}, build on {data.get('build_threads', '?')} threads, "
                 f"tracing on {data.get('trace_threads', 1)}\n{machine}", fontsize=10)
    save(fig, out, f"advice_{safe(scene)}", written)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results")
    ap.add_argument("--out", required=True)
    ap.add_argument("--machine", default="")
    a = ap.parse_args()
    try:
        with open(a.results) as f:
            data = json.load(f)
    except OSError as e:
        fail(f"{a.results}: {e.strerror}")
    except json.JSONDecodeError as e:
        fail(f"{a.results}: not valid JSON ({e})")
    if isinstance(data, dict) and data.get("schema") == "bvhlab.advice/1":
        os.makedirs(a.out, exist_ok=True)
        t = data.get("tool") or {}
        machine = f"{t.get('cpu', a.machine)}, {t.get('compiler', '')} {t.get('flags', '')}".strip()
        written = []
        chart_advice(data, a.out, machine, written)
        for w in written:
            print(w)
        return
    if not isinstance(data, dict) or data.get("schema") != "bvhlab.results/1":
        fail(f"{a.results}: not a bvhlab.results/1 or bvhlab.advice/1 file")
    results = data.get("results", [])
    if not results:
        fail(f"{a.results}: holds no results")
    os.makedirs(a.out, exist_ok=True)
    machine = a.machine or "unknown machine"
    if results[0].get("tool"):
        t = results[0]["tool"]
        machine = f"{t.get('cpu', machine)}, {t.get('compiler', '')} {t.get('flags', '')}".strip()
    written, skipped = [], []
    chart_speed_quality(results, a.out, machine, written)
    for f in (chart_scaling, chart_refit, chart_metrics, chart_lod):
        why = f(results, a.out, machine, written)
        if why:
            skipped.append(why)
    for w in written:
        print(w)
    for s in skipped:
        print(f"skipped {s}")


if __name__ == "__main__":
    main()
