"""The charts of results and advice files: speed against quality, parameter sweeps,
scaling, refit over an animation, quality metrics against measurement, level of
detail, layout widths, and which build pays off (advice). Each chart_* takes the
results and the Output, and draws its chart where the results hold its data, else
says why it skipped it.

Builders of another library (Embree's, the registry's `reference`) are drawn apart
(red squares, dashed advice lines): results.is_reference.
Imports matplotlib: import it after common.import_matplotlib().
"""
import json
import math
import re

import matplotlib.pyplot as plt
from matplotlib.ticker import NullFormatter

from .common import fail, group_by, listed, safe, threads_text
from .figures import DPI, auto_log, colours, finish_layout, log_axis, panel_grid
from .inputs import machine_of
from .labels import label_points
from .results import (builder_of, builder_of_pipeline, cost_ms, cost_range, is_animation, is_reference,
                      is_reference_builder, layout_width, measured, mrays, mrays_spread, passes_of, ray_sets, ray_stats,
                      same_without_refit, spread, stage_ms, target_passes, target_stage_re, tests_per_ray,
                      without_refit)

# What an Embree build's time is: embree_call_ms, the library's own call.
EMBREE_NOTE = "embree_*: the rtcBuildBVH call alone"
TIME_LABEL = f"build time, median (ms; {EMBREE_NOTE})"
TIME_AXIS = "build time, median (ms)"  # beside EMBREE_NOTE in the title
REFERENCE_STYLE = dict(marker="s", color="tab:red")
OURS_STYLE = dict(marker="o", color="tab:blue")


def marker_of(r):
    """A reference builder's points are squares, ours circles."""
    return "s" if is_reference(r) else "o"


def pareto(points):
    """Lower-left front: no other point is both faster and better."""
    front, best = [], math.inf
    for x, y in sorted(points):
        if y < best:
            front.append((x, y))
            best = y
    return front


# ---------------------------------------------------------------- speed vs quality

def sah_label(r):
    return "SAH cost (ct=%g, ci=%g)" % (r["sah"]["ct"], r["sah"]["ci"])


def draw_points(ax, rs, fy):
    """Build time (x, min-max bars) against fy per result; the reference builders
    (Embree's) apart. Returns [(x, y, label)] for the point labels."""
    items = []
    for ref, style, label in ((False, OURS_STYLE, "bvhlab builders"), (True, REFERENCE_STYLE, "Embree rtcBuildBVH")):
        pts = [(cost_ms(r), fy(r), spread(cost_range(r)), r["pipeline"]) for r in rs
               if is_reference(r) == ref and fy(r) is not None and cost_ms(r) > 0]
        if not pts:
            continue
        ax.errorbar([p[0] for p in pts], [p[1] for p in pts],
                    xerr=[[p[2][0] for p in pts], [p[2][1] for p in pts]], ls="none", ms=6, capsize=2,
                    elinewidth=0.8, zorder=3, label=label, **style)
        items += [(p[0], p[1], p[3]) for p in pts]
    front = pareto([(x, y) for x, y, _ in items])
    if len(front) > 1:
        ax.plot([p[0] for p in front], [p[1] for p in front], "--", color="gray", lw=1, label="Pareto front", zorder=2)
    return items


def draw_native(ax, rs):
    """Embree's production BVH (rtcCommitScene), when the results timed it: its build
    times as vertical lines. Returns them."""
    native = next((r["embree_native"] for r in rs if "build_time_ms" in (r.get("embree_native") or {})), None)
    if not native:
        return []
    xs = []
    for q, ls in [(native, ":")] + [(o, "-.") for o in native.get("other", []) if "build_time_ms" in o]:
        xs.append(q["build_time_ms"]["median"])
        ax.axvline(xs[-1], color="tab:red", ls=ls, lw=1, label=f"Embree native scene build ({q['quality']}, median)")
    return xs


def traced_by(rs, set_name):
    """'bvh8, avx512 kernel': what traced set_name in rs (the layouts and kernels named,
    several when the results mix them)."""
    names = sorted({f"{(r.get('layout') or {}).get('name', 'bvh2')}, {ray_stats(r, set_name).get('kernel', '?')} kernel"
                    for r in rs if ray_stats(r, set_name)})
    return "; ".join(names)


def draw_rate_points(ax, rs, set_name, fx):
    """Single-thread Mrays/s (y, slowest-fastest bars) against the quality fx (x)."""
    items = []
    for ref, style, label in ((False, OURS_STYLE, "bvhlab builders"), (True, REFERENCE_STYLE, "Embree rtcBuildBVH")):
        pts = [(fx(r), mrays(r, set_name), mrays_spread(r, set_name), r["pipeline"]) for r in rs
               if is_reference(r) == ref and fx(r) is not None and mrays(r, set_name)]
        if not pts:
            continue
        ax.errorbar([p[0] for p in pts], [p[1] for p in pts],
                    yerr=[[p[2][0] for p in pts], [p[2][1] for p in pts]], ls="none", ms=6, capsize=2,
                    elinewidth=0.8, zorder=3, label=label, **style)
        items += [(p[0], p[1], p[3]) for p in pts]
    return items


def quality_axis(quality, rs, studies):
    """(label, f(r)) of the quality axis --quality names, over one scene's results rs:
    sah (as results state it), epo, blend:a=X (or blend: each scene's weight from a
    metric study among the inputs), measured (ct box + ci triangle tests per ray of
    the first ray set, ct and ci calibrated by a study among the inputs, else 1 and 1)."""
    name, _, arg = quality.partition(":")
    if name == "sah":
        return sah_label(rs[0]), lambda r: r["sah"]["cost"]
    if name == "epo":
        return "EPO cost (ct=%g, ci=%g)" % (rs[0]["sah"]["ct"], rs[0]["sah"]["ci"]), lambda r: (r.get("epo") or {}).get("cost")
    scene = rs[0]["scene"]["name"]
    if name == "blend":
        a = float(arg.split("=", 1)[1]) if arg else None
        where = "given"
        if a is None:
            g = next((g for s in studies for g in s["groups"] if g["scene"] == scene and g.get("blend", {}).get("judged_at")), None)
            if g is None:
                return None, None
            a, where = g["blend"]["judged_at_a"], f"the study's {g['blend']['judged_at']}, {g['ray_set']} rays on {g['layout']}"
        both = [r for r in rs if "epo" in r]
        if not both:
            return None, None
        ms = sum(r["sah"]["cost"] for r in both) / len(both)
        me = sum(r["epo"]["cost"] for r in both) / len(both)
        return (f"blend (1 - a) SAH/mean + a EPO/mean, a = {a:.2f} ({where})",
                lambda r: (1 - a) * r["sah"]["cost"] / ms + a * r["epo"]["cost"] / me if "epo" in r else None)
    # measured
    sets = ray_sets(rs)
    if not sets:
        return None, None
    s0 = sets[0]
    ct = ci = 1.0
    what = "ct = ci = 1"
    cal = next((c for s in studies for c in s.get("calibration", []) if c.get("layout") == "bvh2" and "ct_ns" in c), None)
    if cal:
        ct, ci = cal["ct_ns"]["value"], cal["ci_ns"]["value"]
        what = f"ns, ct = {ct:.2f}, ci = {ci:.2f} calibrated on bvh2 ({cal['kernel']})"
    def f(r):
        st = ray_stats(r, s0)
        if not st or "node_tests" not in st:
            return None
        return ct * st["node_tests"]["mean"] + ci * st["tri_tests"]["mean"]
    return f"measured cost of {s0} rays: ct boxes + ci triangles per ray ({what})", f


def chart_speed_quality(results, o, quality="sah", studies=()):
    ok = [r for r in results if measured(r) and "sah" in r and not is_animation(r)]
    groups = group_by(ok, lambda r: (r["scene"]["name"], r["build"]["threads"]))
    multi_threads = len({t for _, t in groups}) > 1
    if not groups:
        o.skip("speed_vs_quality: no result with a build and its SAH")
    for (scene, threads), rs in groups.items():
        q_label, q_of = quality_axis(quality, rs, studies)
        if q_of is None or not any(q_of(r) is not None for r in rs):
            o.skip(f"speed_vs_quality_{safe(scene)}: --quality {quality} needs "
                   + ("EPO (\"epo\": true), and blend:a=X or a metric study of this scene" if quality.startswith("blend")
                      else "EPO (\"epo\": true)" if quality == "epo" else "a ray set traced"))
            continue
        panels = [(q_label, q_of, None)]
        if quality != "sah":
            panels.append((sah_label(rs[0]), lambda r: r["sah"]["cost"], None))
        if quality != "epo" and any("epo" in r for r in rs):
            panels.append(("EPO cost (ct=%g, ci=%g)" % (rs[0]["sah"]["ct"], rs[0]["sah"]["ci"]),
                           lambda r: (r.get("epo") or {}).get("cost"), None))
        panels += [(f"node + triangle tests per {s} ray (measured mean)", lambda r, s=s: tests_per_ray(r, s), s)
                   for s in ray_sets(rs)]
        # Trace speed against quality: what the tree's quality buys per ray set.
        rate_panels = [s for s in ray_sets(rs) if any(mrays(r, s) for r in rs)]
        fig, axes = panel_grid(len(panels) + len(rate_panels), 6.8, 5.6)
        labels = []
        for ax, (ylabel, fy, set_name) in zip(axes, panels):
            labels.append(draw_points(ax, rs, fy))
            log_axis(ax, "x", [x for x, _, _ in labels[-1]] + draw_native(ax, rs))
            title = ylabel.split(" (")[0] + (f"\n({traced_by(rs, set_name)})" if set_name else "")
            ax.set(xlabel=TIME_LABEL.replace("median (ms;", "median, min-max bars (ms, log;"), ylabel=ylabel,
                   title=title)
            ax.grid(True, which="both", alpha=0.3)
            ax.margins(0.12)
        q_short = "SAH" if quality == "sah" else q_label.split(" (")[0].split(":")[0]
        for ax, set_name in zip(axes[len(panels):], rate_panels):
            labels.append(draw_rate_points(ax, rs, set_name, q_of))
            ax.set(xlabel=q_label, ylabel=f"{set_name} Mrays/s, 1 thread (median, slowest-fastest bars)",
                   title=f"{set_name} trace speed vs {q_short}\n({traced_by(rs, set_name)})")
            ax.grid(True, which="both", alpha=0.3)
            ax.margins(0.12)
        tri = rs[0]["scene"]["triangles"]
        title = f"Speed vs quality: {scene} ({tri:,} triangles), {threads_text(threads)}\n{o.machine}"
        label_points(fig, axes, labels, lambda key: finish_layout(fig, title, axes, key=key))
        o.save(fig, f"speed_vs_quality_{safe(scene)}" + (f"_t{threads}" if multi_threads else ""))


# ---------------------------------------------------------------- parameter sweeps

def stages_of(r):
    """The pipeline's stages: its builder and its passes in order."""
    return (builder_of(r),) + tuple(p.get("pass", "?") for p in passes_of(r))


def params_of(r):
    """Every resolved parameter of a result: builder and common keys by name, a pass's
    keys as pass.key (pass#k.key for the k-th repeat of a pass)."""
    cfg = r.get("config") or {}
    out = {k: v for k, v in cfg.items() if k not in ("builder", "passes")}
    seen = {}
    for p in passes_of(r):
        name = p.get("pass", "?")
        seen[name] = seen.get(name, 0) + 1
        prefix = name if seen[name] == 1 else f"{name}#{seen[name]}"
        out.update({f"{prefix}.{k}": v for k, v in p.items() if k != "pass"})
    return {k: json.dumps(v) if isinstance(v, (list, dict)) else v for k, v in out.items()}


def swept_params(rs):
    """Parameters with several values among results sharing their pipeline stages."""
    values = {}
    for r in rs:
        for k, v in params_of(r).items():
            values.setdefault(k, set()).add(v)
    return sorted(k for k, vs in values.items() if len(vs) > 1)


def find_sweeps(results):
    """{(scene, param): [(series label, threads, results)]}, a series per thread count
    and value of the other swept parameters, and {scene: results in no sweep}."""
    ok = [r for r in results if measured(r) and "sah" in r and r.get("config") and not is_animation(r)]
    sweeps, in_sweep = {}, set()
    for (scene, stages), rs in group_by(ok, lambda r: (r["scene"]["name"], stages_of(r))).items():
        swept = swept_params(rs)
        for param in swept:
            others = [k for k in swept if k != param]

            def series_key(r):
                return (r["build"]["threads"],) + tuple(str(params_of(r).get(k)) for k in others)
            for sub_key, sub in group_by(rs, series_key).items():
                if len({params_of(r).get(param) for r in sub}) < 2:
                    continue
                label = "+".join(stages) + "".join(f", {k}={v}" for k, v in zip(others, sub_key[1:]))
                sweeps.setdefault((scene, param), []).append((label, sub_key[0], sub))
                in_sweep.update(id(r) for r in sub)
    rest = group_by([r for r in ok if id(r) not in in_sweep], lambda r: r["scene"]["name"])
    return sweeps, rest


def sweep_axis(ax, param, values):
    """x = the parameter: log scale when it spans more than 8x, ticks at the values (in
    order, evenly spaced, where they are not numbers). Returns value -> x."""
    ax.set_xlabel(param)
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        cats = sorted({str(v) for v in values})
        ax.set_xticks(range(len(cats)), cats)
        return lambda v: cats.index(str(v))
    vals = sorted(set(values))
    if vals[0] > 0 and vals[-1] / vals[0] > 8:
        ax.set_xscale("log", base=2 if all(float(v).is_integer() for v in vals) else 10)
        ax.set_xlabel(param + " (log scale)")
    elif vals[0] == 0 and len(vals) > 2 and vals[-1] / vals[1] > 8:
        # A sweep from 0 (sbvh's alpha over 0, 1e-5, ..., 1): a log axis past the
        # smallest positive value, linear from 0 to it, so 0 gets a place of its own
        # instead of squeezing the rest against the left edge of a linear axis.
        ax.set_xscale("symlog", linthresh=vals[1], linscale=0.5)
        ax.set_xlabel(param + " (log scale past " + f"{vals[1]:g}" + ", linear from 0)")
    ax.set_xticks(vals, [f"{v:g}" for v in vals])
    ax.xaxis.set_minor_formatter(NullFormatter())
    return float


def sweep_panels(rs):
    """(title, y label, value, error bars) of each panel of a sweep chart."""
    none = lambda r: (0.0, 0.0)
    panels = [("SAH cost", sah_label(rs[0]), lambda r: r["sah"]["cost"], none),
              ("build time, median, min-max bars", f"ms ({EMBREE_NOTE})", cost_ms,
               lambda r: spread(cost_range(r)))]
    for s in ray_sets(rs):
        if any(mrays(r, s) for r in rs):
            panels.append((f"{s} rays, 1 thread", "Mrays/s (median, min-max bars)", lambda r, s=s: mrays(r, s),
                           lambda r, s=s: mrays_spread(r, s)))
        else:
            panels.append((f"{s} rays", f"node + triangle tests per {s} ray", lambda r, s=s: tests_per_ray(r, s), none))
    return panels


def draw_sweep_series(ax, series, param, to_x, fy, fe, several_threads):
    for k, (label, t, sub) in enumerate(series):
        pts = sorted((to_x(params_of(r)[param]), fy(r), fe(r)) for r in sub if fy(r) is not None)
        if pts:
            ax.errorbar([p[0] for p in pts], [p[1] for p in pts], yerr=[[p[2][0] for p in pts], [p[2][1] for p in pts]],
                        marker="o", ms=4, lw=1.2, capsize=3, color=f"C{k % 10}",
                        label=label + (f", {threads_text(t)}" if several_threads else ""))


def draw_references(ax, refs, fy, threads_shown, several_threads, first_colour):
    """The scene's other pipelines as horizontal lines. The panel's range is the sweep's
    (widened by half its height to take in near references); a reference beyond it is
    named at the panel's edge with its value, so it does not flatten the sweep."""
    ax.autoscale_view()
    lo, hi = ax.get_ylim()
    pad = 0.5 * (hi - lo)
    beyond = {True: [], False: []}
    for k, r in enumerate(refs):
        y = fy(r)
        if y is None or r["build"]["threads"] not in threads_shown:
            continue
        label = r["pipeline"] + (f", {threads_text(r['build']['threads'])}" if several_threads else "")
        if lo - pad <= y <= hi + pad:
            ax.axhline(y, ls=(0, (4, 2)), lw=1, color=f"C{(first_colour + k) % 10}", label=f"{label} (reference)")
            lo, hi = min(lo, y), max(hi, y)
        else:
            beyond[y > hi].append(f"{label}: {y:.3g}")
    room = 0.08 * (hi - lo)  # for the notes of references beyond the panel
    ax.set_ylim(lo - room * bool(beyond[False]), hi + room * bool(beyond[True]))
    for above, names in beyond.items():
        if names:
            ax.text(0.99, 0.98 if above else 0.02, ("above: " if above else "below: ") + ", ".join(names),
                    transform=ax.transAxes, ha="right", va="top" if above else "bottom", fontsize=7, color="0.3",
                    bbox=dict(facecolor="white", alpha=0.8, edgecolor="none", pad=1))


def chart_sweeps(results, o):
    sweeps, rest = find_sweeps(results)
    if not sweeps:
        o.skip("sweep_<param>_<scene>: no parameter takes several values among results of one pipeline")
    for (scene, param), series in sorted(sweeps.items()):
        rs = [r for _, _, sub in series for r in sub]
        threads = {t for _, t, _ in series}
        refs = (rest.get(scene) or [])[:8]
        panels = sweep_panels(rs + refs)
        fig, axes = panel_grid(len(panels), 6.0, 4.6)
        for ax, (title, ylabel, fy, fe) in zip(axes, panels):
            to_x = sweep_axis(ax, param, [params_of(r)[param] for r in rs])
            draw_sweep_series(ax, series, param, to_x, fy, fe, len(threads) > 1)
            draw_references(ax, refs, fy, threads, len(threads) > 1, len(series))
            ax.set(title=title, ylabel=ylabel)
            ax.grid(True, which="both", alpha=0.3)
        tri = rs[0]["scene"]["triangles"]
        finish_layout(fig, f"Sweep of {param}: {scene} ({tri:,} triangles), "
                           f"{threads_text(*sorted(threads))}\n{o.machine}", axes, legend_cols=3)
        o.save(fig, f"sweep_{safe(param)}_{safe(scene)}")


# ---------------------------------------------------------------- scaling

SUBDIV = re.compile(r"@subdiv=\d+")
PROC_N = re.compile(r"^(proc:[^:@]+)(?::([^@]*))?")


def size_base(name):
    """The scene a name is at some size of: X@subdiv=K and X are one mesh at several
    sizes, and so are proc:NAME scenes differing only in n."""
    name = SUBDIV.sub("", name)
    m = PROC_N.match(name)
    if not m:
        return name
    keys = [k for k in (m.group(2) or "").split(",") if k and not k.startswith("n=")]
    return m.group(1) + (":" + ",".join(keys) if keys else "") + name[m.end():]


def size_series(ok):
    """{base scene: results} of the bases seen at 2+ triangle counts."""
    fam = group_by(ok, lambda r: size_base(r["scene"]["name"]))
    return {b: rs for b, rs in fam.items() if len({r["scene"]["triangles"] for r in rs}) >= 2}


def thread_series(ok):
    """{pipeline: (scene, results)}: per pipeline, the largest scene it ran at 2+ thread counts."""
    out = {}
    for (p, scene), rs in group_by(ok, lambda r: (r["pipeline"], r["scene"]["name"])).items():
        if len({r["build"]["threads"] for r in rs}) < 2:
            continue
        if p not in out or rs[0]["scene"]["triangles"] > out[p][1][0]["scene"]["triangles"]:
            out[p] = (scene, rs)
    return out


def draw_sizes(ax_time, ax_rate, families, colour):
    xs, ts, rates = [], [], []
    for k, (base, rs) in enumerate(sorted(families.items())):
        for p, prs in sorted(group_by(rs, lambda r: r["pipeline"]).items()):
            max_t = max(r["build"]["threads"] for r in prs)
            pts = sorted((r["scene"]["triangles"], cost_ms(r), spread(cost_range(r))) for r in prs
                         if r["build"]["threads"] == max_t and r["scene"]["triangles"] > 0)
            if len(pts) < 2:
                continue
            label = p + (f" ({base})" if len(families) > 1 else "") + f", {threads_text(max_t)}"
            style = dict(marker=marker_of(prs[0]), ms=4, lw=1, label=label, color=colour[p],
                         ls=["-", "--", ":", "-."][k % 4])
            ax_time.errorbar([a for a, _, _ in pts], [b for _, b, _ in pts],
                             yerr=[[e[0] for _, _, e in pts], [e[1] for _, _, e in pts]], capsize=2, **style)
            ax_rate.plot([a for a, _, _ in pts], [a / b / 1e3 for a, b, _ in pts], **style)
            xs += [a for a, _, _ in pts]
            ts += [b for _, b, _ in pts]
            rates += [a / b / 1e3 for a, b, _ in pts]
    for ax, ys in ((ax_time, ts), (ax_rate, rates)):
        auto_log(ax, "x", xs)
        auto_log(ax, "y", ys)
    ax_time.set(xlabel="triangles", ylabel=TIME_AXIS, title="build time vs scene size (most threads)")
    ax_rate.set(xlabel="triangles", ylabel="Mtris/s (triangles / median build time)", title="build throughput")


def draw_threads(ax, series, colour):
    for p, (scene, rs) in sorted(series.items()):
        pts = sorted((r["build"]["threads"], cost_ms(r), spread(cost_range(r))) for r in rs)
        ax.errorbar([a for a, _, _ in pts], [b for _, b, _ in pts],
                    yerr=[[e[0] for _, _, e in pts], [e[1] for _, _, e in pts]], color=colour[p],
                    marker=marker_of(rs[0]), ms=4, lw=1, capsize=2, label=f"{p} ({scene})")
    counts = sorted({r["build"]["threads"] for _, rs in series.values() for r in rs})
    ax.set_xticks(counts, [str(c) for c in counts])
    ax.set(xlabel="threads", ylabel=TIME_AXIS, title="build time vs threads (largest scene each ran on)")


def chart_scaling(results, o):
    ok = [r for r in results if measured(r) and not is_animation(r)]
    if not ok:
        o.skip("scaling: no measured build outside an animation")
        return
    families, threads = size_series(ok), thread_series(ok)
    if not families:
        o.skip(f"scaling (size panels): the scenes ({listed({r['scene']['name'] for r in ok})}) are not one mesh "
               "at several sizes (the size series takes X with X@subdiv=K, or proc: scenes differing only in n)")
    if not threads:
        o.skip("scaling (threads panel): no pipeline ran at 2+ thread counts on one scene")
    if not families and not threads:
        return
    fig, axes = panel_grid(2 * bool(families) + bool(threads), 6.4, 5.0)
    colour = colours(r["pipeline"] for r in ok)
    if families:
        draw_sizes(axes[0], axes[1], families, colour)
    if threads:
        draw_threads(axes[-1], threads, colour)
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    finish_layout(fig, f"Scaling: build time, median with min-max bars ({EMBREE_NOTE})\n{o.machine}")
    o.save(fig, "scaling")


# ---------------------------------------------------------------- refit

def refit_series(refits, rebuilds, o):
    """{label: [(amplitude, SAH ratio, ms saved)]}; a pipeline whose rebuild is absent is skipped and said so."""
    series, missing = {}, set()
    for r in refits:
        frame = r["experiment"]["refit_to"]
        rb = next((b for b in rebuilds.get(frame, []) if same_without_refit(r, b)), None)
        refit_ms = next((stage_ms(r, n) for n in target_passes() if stage_ms(r, n) is not None), None)
        if rb is None:
            missing.add(r["pipeline"])
            continue
        if refit_ms is None:
            continue
        # The refit pipeline's own time includes its frame-0 build; what an animation
        # pays per frame is the refit stage alone.
        amp = float(frame.rsplit("=", 1)[1])
        label = f"{r['pipeline']} vs {without_refit(r)} rebuilt per frame"
        series.setdefault(label, []).append(
            (amp, r["sah"]["cost"] / rb["sah"]["cost"], rb["build"]["time_ms"]["median"] - refit_ms))
    for p in sorted(missing):
        o.skip(f"refit series {p}: the results hold no rebuild of {target_stage_re().sub('', p)} "
               "(the same pipeline without its refit stage) on the frames")
    return series


def chart_refit(results, o):
    refits = [r for r in results if (r.get("experiment") or {}).get("refit_to") and measured(r)]
    if not refits:
        o.skip("refit: no animation results")
        return
    if not target_passes():
        o.skip("refit: no --registry (bvhlab builders --json), so no pass is known to move a tree to the frames")
        return
    rebuilds = group_by([r for r in results if measured(r) and not (r.get("experiment") or {}).get("refit_to")],
                        lambda r: r["scene"]["name"])
    series = refit_series(refits, rebuilds, o)
    if not series:
        o.skip("refit: no refit pipeline has its rebuild (the same pipeline without the refit stage) to compare with")
        return
    fig, axes = panel_grid(2, 6.8, 5.0)
    for label, pts in sorted(series.items()):
        pts.sort()
        axes[0].plot([a for a, _, _ in pts], [q for _, q, _ in pts], marker="o", label=label)
        axes[1].plot([a for a, _, _ in pts], [s for _, _, s in pts], marker="o", label=label)
    axes[0].axhline(1.0, color="gray", lw=0.8)
    axes[0].set(xlabel="deformation (frame amplitude)", ylabel="SAH refitted / SAH rebuilt", title="refit quality loss")
    axes[1].set(xlabel="deformation (frame amplitude)", ylabel="rebuild ms - refit stage ms (medians)",
                title="time saved per frame by refitting")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    base = refits[0]["scene"]["name"].split("@twist=")[0].split("@wave=")[0]
    finish_layout(fig, f"Refit over an animation: {base}, each refit against the same pipeline without "
                       f"its refit stage\n{o.machine}", axes, legend_cols=2)
    o.save(fig, "refit")


# ---------------------------------------------------------------- metrics vs measurement

def kendall_tau(xs, ys):
    n, s = len(xs), 0
    for i in range(n):
        for j in range(i + 1, n):
            a = (xs[i] - xs[j]) * (ys[i] - ys[j])
            s += (a > 0) - (a < 0)
    return 2.0 * s / (n * (n - 1)) if n > 1 else float("nan")


def pearson_r(xs, ys):
    """The correlation with its sign (R² hid it: higher SAH with faster rays read as a
    good fit)."""
    n = len(xs)
    mx, my = sum(xs) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs)
    syy = sum((y - my) ** 2 for y in ys)
    sxy = sum((x - mx) * (y - my) for x, y in zip(xs, ys))
    return sxy / math.sqrt(sxx * syy) if sxx > 0 and syy > 0 else float("nan")


def r_squared(xs, ys):
    r = pearson_r(xs, ys)
    return r * r


def wide_sah(r):
    """The SAH of what the rays traversed: the layout's own (layout.sah, the wide tree's
    cost) where the result has one, else the binary tree's."""
    lay = r.get("layout") or {}
    return (lay.get("sah") or {}).get("cost") if lay.get("width", 2) > 2 else r["sah"]["cost"]


def metric_points(results, set_name):
    """(scene, pipeline, SAH of the traced layout, EPO or None, ns per ray, layout) of each
    result that traced set_name."""
    pts = []
    for r in results:
        m = mrays(r, set_name)
        if r.get("error") or is_animation(r) or "sah" not in r or not m:
            continue
        pts.append((r["scene"]["name"], r["pipeline"], wide_sah(r), (r.get("epo") or {}).get("cost"), 1e3 / m,
                    (r.get("layout") or {}).get("name", "bvh2")))
    return pts


def draw_metric(ax, sp, mname, k, set_name, scene, summary):
    """One scene's trees: the metric (x) against the measured time per ray (y), each point
    labelled; the statistics go in the title, so that no box covers a point."""
    xs, ys = [p[k] for p in sp], [p[4] for p in sp]
    ax.scatter(xs, ys, s=30, color="tab:blue", zorder=3)
    for p in sp:
        ax.annotate(p[1], (p[k], p[4]), fontsize=6, xytext=(3, 3), textcoords="offset points")
    r, tau = pearson_r(xs, ys), kendall_tau(xs, ys)
    layouts = sorted({p[5] for p in sp})
    summary.setdefault(scene, {})[mname] = {"r": r, "r2": r * r, "kendall_tau": tau, "n": len(sp), "ray_set": set_name,
                                            "layouts": layouts}
    what = f"{mname} of {', '.join(layouts)}" if mname == "SAH" else mname
    ax.set(xlabel=f"{what} cost", ylabel=f"time per {set_name} ray (ns, 1 thread)",
           title=f"{scene}: {what} vs {set_name} ray time\nPearson r = {r:+.2f}, Kendall τ = {tau:+.2f}, n = {len(sp)}")
    ax.grid(True, alpha=0.3)
    ax.margins(0.15)


def chart_metrics(results, o):
    by_set = {s: metric_points(results, s) for s in ray_sets([r for r in results if not r.get("error")])}
    by_set = {s: p for s, p in by_set.items() if len(p) >= 3}
    if not by_set:
        o.skip("metric_vs_measurement: needs at least 3 results that traced one ray set")
        return
    has_epo = any(p[3] is not None for pts in by_set.values() for p in pts)
    metrics = [("SAH", 2)] + ([("EPO", 3)] if has_epo else [])
    # One row per (ray set, scene): each scene on its own axes, its trees labelled.
    rows = [(s, scene, [p for p in pts if p[0] == scene]) for s, pts in by_set.items()
            for scene in sorted({p[0] for p in pts})]
    rows = [(s, scene, sp) for s, scene, sp in rows if len(sp) >= 2]
    if not rows:
        o.skip("metric_vs_measurement: needs at least 2 trees of one scene that traced one ray set")
        return
    fig, axes = plt.subplots(len(rows), len(metrics), figsize=(7 * len(metrics), 5.2 * len(rows)), squeeze=False,
                             dpi=DPI)
    per_set = {}
    for row, (set_name, scene, sp) in zip(axes, rows):
        for ax, (mname, k) in zip(row, metrics):
            pts = [p for p in sp if p[k] is not None]
            if len(pts) < 2:
                ax.set_axis_off()
                continue
            draw_metric(ax, pts, mname, k, set_name, scene, per_set.setdefault(set_name, {}))
    finish_layout(fig, f"Quality metrics against measurement, per ray set and scene ({', '.join(by_set)})\n"
                       f"r < 0: the lower-cost trees traced slower\n{o.machine}")
    o.save(fig, "metric_vs_measurement")
    # per_scene: the first ray set, as before; per_ray_set: every one.
    o.side_file("metric_summary.json", {"schema": "bvhlab.metric_summary/1", "per_scene": next(iter(per_set.values())),
                                        "per_ray_set": per_set})


# ---------------------------------------------------------------- level of detail

def trace_ns(r, set_name):
    m = mrays(r, set_name)
    return 1e3 / m if m else None


def draw_lod_panel(ax, by_p, fx, fy, xlabel, ylabel):
    xs, ys = [], []
    for p, prs in sorted(by_p.items()):
        pts = sorted((r["scene"]["lod"]["ratio"], fx(r), fy(r)) for r in prs)
        pts = [q for q in pts if q[1] is not None]
        if not pts:
            continue
        ax.plot([q[1] for q in pts], [q[2] for q in pts], marker=marker_of(prs[0]),
                ms=4, lw=1, label=p)
        for ratio, x, y in pts:
            ax.annotate(f"{ratio:g}", (x, y), textcoords="offset points", xytext=(3, 3), fontsize=6)
        xs += [q[1] for q in pts]
        ys += [q[2] for q in pts]
    auto_log(ax, "x", xs)
    # Errors are >= 0: symlog from 0 up (linear below 1e-4), so no negative tick appears.
    ax.set_yscale("symlog", linthresh=1e-4)
    ax.set_ylim(0, 2 * max(ys + [1e-4]))
    ax.set(xlabel=xlabel, ylabel=ylabel)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)


def chart_lod(results, o):
    lods = [r for r in results if measured(r) and (r.get("scene") or {}).get("lod")]
    if not lods:
        o.skip("lod_tradeoff: no @lod results")
        return
    for full, rs in sorted(group_by(lods, lambda r: r["scene"]["lod"]["full"]).items()):
        cols = [(TIME_LABEL, cost_ms)]
        cols += [(f"trace time per {s} ray (ns, 1 thread)", lambda r, s=s: trace_ns(r, s)) for s in ray_sets(rs)[:1]]
        rows = [("Hausdorff / bbox diagonal", lambda r: r["scene"]["lod"]["hausdorff"]),
                ("primary rays that differ (hit/miss or > %g diag)" %
                 rs[0]["scene"]["lod"]["image_diff"]["tolerance_rel"],
                 lambda r: r["scene"]["lod"]["image_diff"]["fraction"])]
        fig, axes = plt.subplots(len(rows), len(cols), figsize=(7 * len(cols), 4.6 * len(rows)), squeeze=False,
                                 dpi=DPI)
        by_p = group_by(rs, lambda r: r["pipeline"])
        for i, (ylabel, fy) in enumerate(rows):
            for k, (xlabel, fx) in enumerate(cols):
                draw_lod_panel(axes[i][k], by_p, fx, fy, xlabel, ylabel)
        tri = max(r["scene"]["lod"]["triangles_full"] for r in rs)
        finish_layout(fig, f"Level of detail: error vs cost, {full} ({tri:,} triangles at R=1; labels: R)\n{o.machine}")
        o.save(fig, f"lod_tradeoff_{safe(full)}")


# ---------------------------------------------------------------- layouts

def layout_variant(r):
    """What tells apart layouts of one width: the collapse and any other parameter the
    experiment file set (bvh8:collapse=sah,max_leaf_size=4 -> "sah, max_leaf_size=4")."""
    lay = r.get("layout") or {}
    if layout_width(r) == 2:
        return None
    text = (r.get("experiment") or {}).get("layout", "")
    rest = [kv for kv in text.partition(":")[2].split(",") if kv and not kv.startswith("collapse=")]
    # The layout's family without its width (bvh4q, bvh8q -> "bvhq"), so that a quantized
    # line is not drawn through the uncompressed points of its collapse.
    family = "".join(c for c in lay.get("name", "bvh") if not c.isdigit())
    head = lay.get("collapse", "?") if family == "bvh" else family + " " + lay.get("collapse", "?")
    return ", ".join([head] + rest)




def layout_lines(rs):
    """{(pipeline, variant): [(width, result)]}: the wide results of each collapse, each
    line starting at the pipeline's bvh2 result."""
    by_pipeline = group_by(rs, lambda r: r["pipeline"])
    lines = {}
    for p, prs in by_pipeline.items():
        binary = [r for r in prs if layout_width(r) == 2][:1]
        variants = sorted({layout_variant(r) for r in prs if layout_width(r) != 2})
        for v in variants or [None]:
            pts = binary + [r for r in prs if layout_width(r) != 2 and layout_variant(r) == v]
            lines[(p, v)] = sorted(((layout_width(r), r) for r in pts), key=lambda q: q[0])
    return lines


def layout_panels(set_name):
    def counter(name):
        return lambda r: ((ray_stats(r, set_name) or {}).get(name) or {}).get("mean")
    return [(f"nodes entered per {set_name} ray", "node_visits (mean)", counter("node_visits"), None),
            (f"box tests per {set_name} ray", "node_tests (mean; child boxes tested)", counter("node_tests"), None),
            (f"triangle tests per {set_name} ray", "tri_tests (mean)", counter("tri_tests"), None),
            (f"{set_name} rays, 1 thread", "Mrays/s (median, min-max bars)", lambda r: mrays(r, set_name),
             lambda r: mrays_spread(r, set_name))]


def draw_native_rate(ax, rs, set_name):
    """Embree's native BVH on the same rays, once per scene: a horizontal line."""
    r = next((r for r in rs if ((r.get("embree_native") or {}).get("rays") or {}).get(set_name)), None)
    m = r["embree_native"]["rays"][set_name].get("mrays_per_s") if r else None
    if m:
        ax.axhline(m, color="tab:red", ls=":", lw=1.2, label="Embree native BVH (rtcCommitScene, medium)")


def chart_layouts(results, o):
    ok = [r for r in results if not r.get("error") and r.get("rays") and "sah" in r and not is_animation(r)]
    if len({layout_width(r) for r in ok}) < 2:
        o.skip("layout_width_<scene>_<set>: the results hold one layout width (an experiment's \"layouts\" gives more)")
        return
    groups = group_by(ok, lambda r: (r["scene"]["name"], r["build"]["threads"]))
    multi_threads = len({t for _, t in groups}) > 1
    for (scene, threads), rs in groups.items():
        widths = sorted({layout_width(r) for r in rs})
        if len(widths) < 2:
            o.skip(f"layout_width_{safe(scene)}: one layout width on this scene")
            continue
        lines = layout_lines(rs)
        colour = colours(p for p, _ in lines)
        styles = {v: ls for v, ls in zip(sorted({v for _, v in lines}, key=str), ["-", "--", ":", "-."] * 4)}
        for set_name in ray_sets(rs):
            panels = layout_panels(set_name)
            fig, axes = panel_grid(len(panels), 5.4, 4.4, ncols_max=4)
            for ax, (title, ylabel, fy, fe) in zip(axes, panels):
                for (p, v), line in sorted(lines.items(), key=lambda q: (q[0][0], str(q[0][1]))):
                    pts = [(w, fy(r), fe(r) if fe else (0.0, 0.0)) for w, r in line if fy(r) is not None]
                    if not pts:
                        continue
                    ax.errorbar([q[0] for q in pts], [q[1] for q in pts],
                                yerr=[[q[2][0] for q in pts], [q[2][1] for q in pts]] if fe else None,
                                marker=marker_of(line[0][1]), ms=4, lw=1.2, capsize=2,
                                color=colour[p], ls=styles[v], label=p + (f", {v}" if v else ""))
                if fe:
                    draw_native_rate(ax, rs, set_name)
                ax.set_xticks(widths, [str(w) for w in widths])
                ax.set(title=title, xlabel="width (children per node)", ylabel=ylabel)
                ax.set_ylim(bottom=0)
                ax.grid(True, alpha=0.3)
            tri = rs[0]["scene"]["triangles"]
            finish_layout(fig, f"Layouts: {set_name} rays against the width, {scene} ({tri:,} triangles), "
                               f"{threads_text(threads)}\n{o.machine}", axes, legend_cols=4)
            o.save(fig, f"layout_width_{safe(scene)}_{safe(set_name)}" + (f"_t{threads}" if multi_threads else ""))


# ---------------------------------------------------------------- advice

def chart_advice(data, o):
    ranking = data.get("ranking") or []
    if not ranking:
        fail("the advice file has an empty ranking")
    n = max(1, data.get("rays", 1))
    cross = [c["rays"] for c in data.get("crossovers", []) if c.get("rays", 0) > 0]
    lo = max(1.0, min([n] + cross) / 100.0)
    hi = max([n] + cross) * 100.0
    xs = [lo * (hi / lo) ** (i / 200.0) for i in range(201)]
    fig, ax = plt.subplots(figsize=(9, 5.6), dpi=DPI)
    for e in ranking:
        ys = [e["build_ms"] + x * e["ns_per_ray"] * 1e-6 for x in xs]
        # advise --json says which entries are a reference; files from before it, the registry.
        reference = e.get("reference", is_reference_builder(builder_of_pipeline(e["pipeline"])))
        ax.plot(xs, ys, lw=1.4, ls="--" if reference else "-", label=e["pipeline"])
    ax.axvline(n, color="black", lw=0.8, ls=":")
    ax.annotate(f"N = {n:,}", (n, 0), xycoords=("data", "axes fraction"), textcoords="offset points",
                xytext=(4, 8), fontsize=8)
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
    machine = machine_of(data.get("tool"), o.machine)
    fig.suptitle(f"Which build pays off: {scene}, build on {data.get('build_threads', '?')} threads, "
                 f"tracing on {data.get('trace_threads', 1)}\n{machine}", fontsize=10)
    o.save(fig, f"advice_{safe(scene)}")


