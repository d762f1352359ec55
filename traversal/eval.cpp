// evaluate(): see eval.hpp for what is measured and how.
#include "traversal/eval.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <iomanip>
#include <set>
#include <sstream>

#include "core/error.hpp"
#include "core/stats.hpp"
#include "traversal/embree_scene.hpp"
#include "traversal/traverse.hpp"

namespace bvhlab {

namespace {

Timing timing_of(std::vector<double> ms) {
  const MedianMinMax s = median_min_max(std::move(ms));
  Timing t;
  t.median_ms = s.median;
  t.min_ms = s.min;
  t.max_ms = s.max;
  return t;
}

template <class F>
Timing time_runs(uint32_t repeats, F&& run) {
  run();  // warm-up: page faults, caches, TBB workers
  std::vector<double> ms;
  for (uint32_t r = 0; r < std::max(1u, repeats); ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    run();
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  return timing_of(std::move(ms));
}

double mrays(uint64_t count, double ms) { return ms > 0.0 ? double(count) / (ms * 1e3) : 0.0; }


uint64_t count_hits(const std::vector<Hit>& hits) {
  return uint64_t(std::count_if(hits.begin(), hits.end(), [](const Hit& h) { return h.hit(); }));
}

uint64_t count_refused(const std::vector<Ray>& rays) {
  return uint64_t(std::count_if(rays.begin(), rays.end(), [](const Ray& r) { return !embree_accepts(r); }));
}

// Embree's speed at `quality`, with Embree's default scene flags: what a user of Embree
// gets without asking (the robust scene, slower, stays the reference of hits).
EmbreeNativeEval embree_eval(EmbreeQuality quality, const std::vector<RaySet>& sets, Executor& exec,
                             const EvalOptions& opt, const Scene& scene, uint64_t& rejected,
                             const std::string& accel = "default", uint32_t build_runs = 0) {
  EmbreeNativeEval e;
  e.quality = to_string(quality);
  e.flags = to_string(EmbreeFlags::Default);
  e.accel = accel;
  // The first build is cold (Embree's thread pool and allocator warm up in it); time
  // fresh builds of the same quality and flags.
  std::unique_ptr<EmbreeScene> fast;
  exec.run_embree([&] { fast = std::make_unique<EmbreeScene>(scene, quality, EmbreeFlags::Default, accel); });
  const EmbreeScene& es = *fast;
  e.memory_bytes = es.memory_bytes();
  build_runs = std::max(build_runs, opt.embree_build_runs);
  if (build_runs > 0) {
    std::vector<double> ms;
    for (uint32_t r = 0; r < build_runs; ++r)
      ms.push_back(
          exec.run_embree([&] { return EmbreeScene(scene, quality, EmbreeFlags::Default, accel).build_ms(); }));
    e.build = timing_of(std::move(ms));
    e.build_ms = e.build.median_ms;
  }
  for (const RaySet& s : sets) {
    EmbreeSetEval r;
    r.name = s.name;
    r.count = s.rays.size();
    r.refused = count_refused(s.rays);
    std::vector<Hit> hits(s.rays.size());
    r.time_single = time_runs(opt.timing_repeats, [&] { exec.run_embree([&] { es.trace(s.rays, s.query, hits); }); });
    r.hits = count_hits(hits);
    r.time_all_threads = time_runs(opt.timing_repeats, [&] { es.trace_parallel(s.rays, s.query, hits, exec); });
    const uint64_t traced = r.count - r.refused;
    if (r.count > 0 && traced == 0) {
      r.mrays_per_s = r.mrays_per_s_all_threads = std::nullopt;  // timed only the refusals
    } else {
      r.mrays_per_s = mrays(traced, r.time_single.median_ms);
      r.mrays_per_s_all_threads = mrays(traced, r.time_all_threads.median_ms);
    }
    e.rays.push_back(std::move(r));
  }
  rejected += es.rejected();
  return e;
}

}  // namespace

EmbreeNativeEval embree_native_build(const Scene& scene, EmbreeQuality quality, Executor& exec, uint32_t runs) {
  EmbreeNativeEval e;
  e.quality = to_string(quality);
  e.flags = to_string(EmbreeFlags::Default);
  exec.run_embree([&] {  // Embree's thread pool and allocator
    EmbreeScene warm(scene, quality, EmbreeFlags::Default);
    e.memory_bytes = warm.memory_bytes();
  });
  std::vector<double> ms;
  for (uint32_t r = 0; r < std::max(1u, runs); ++r)
    ms.push_back(exec.run_embree([&] { return EmbreeScene(scene, quality, EmbreeFlags::Default).build_ms(); }));
  e.build = timing_of(std::move(ms));
  e.build_ms = e.build.median_ms;
  return e;
}

CountSummary summarize_counts(std::vector<uint32_t> v) {
  CountSummary s;
  if (v.empty()) return s;
  double sum = 0.0;
  for (uint32_t x : v) sum += x;
  s.mean = sum / double(v.size());
  double ss = 0.0;
  for (uint32_t x : v) ss += (double(x) - s.mean) * (double(x) - s.mean);
  s.stddev = std::sqrt(ss / double(v.size()));
  // Nearest rank: the ceil(0.99 n)-th smallest value.
  const size_t rank = (99 * v.size() + 99) / 100;  // ceil(0.99 n), >= 1
  std::nth_element(v.begin(), v.begin() + (rank - 1), v.end());
  s.p99 = v[rank - 1];
  s.max = *std::max_element(v.begin(), v.end());
  return s;
}

std::vector<std::string> timing_noise(const Timing& single, const Timing& all, unsigned threads) {
  std::vector<std::string> why;
  auto spread = [&](const Timing& t, const char* what) {
    if (t.median_ms < kNoisyMinMs || !(t.min_ms > 0.0) || t.max_ms <= kNoisyTimingFactor * t.min_ms) return;
    std::ostringstream os;
    os << what << ": slowest run " << std::fixed << std::setprecision(2) << t.max_ms / t.min_ms << "x the fastest";
    why.push_back(os.str());
  };
  spread(single, "1 thread");
  if (threads > 1) {
    spread(all, "all threads");
    if (all.median_ms >= kNoisyMinMs && all.median_ms > single.median_ms)
      why.push_back("all threads slower than 1 thread");
  }
  return why;
}

EvalResult evaluate(const Scene& scene, const Tree& tree, const std::vector<std::string>& ray_sets,
                    const EvalOptions& opt, const RayTracer* tracer) {
  std::set<std::string> seen;
  // The robust scene answers what brute force cannot: hits on big scenes, and the
  // primary hits the secondary sets start from. Embree's timings build scenes of their
  // own (embree_eval), so they need no oracle.
  bool need_oracle = scene.included_count() > opt.brute_force_max;
  bool secondary = false;  // some set starts at the primary hits
  for (const auto& n : ray_sets) {
    const RaySetInfo& info = ray_set_info(n);  // throws InputError on unknown names
    if (!seen.insert(n).second) throw InputError("ray set '" + n + "' given twice");
    secondary |= info.needs_primary_hits;
  }
  need_oracle |= secondary;
  Executor exec(opt.threads);
  EvalResult res;
  res.threads = exec.threads();
  res.trace_runs = std::max(1u, opt.timing_repeats);

  // Embree's builders run on oneTBB (Debian builds it with TBB tasking), so building
  // inside the executor's (Embree) arena keeps them to `threads` threads as well.
  std::unique_ptr<EmbreeScene> oracle;
  if (need_oracle) exec.run_embree([&] { oracle = std::make_unique<EmbreeScene>(scene, EmbreeQuality::Medium); });
  std::vector<RaySet> sets = make_ray_sets(scene, ray_sets, opt.rays, oracle.get());
  const size_t named = sets.size();
  for (const RaySet& g : opt.given) {
    if (!seen.insert(g.name).second) throw InputError("ray set '" + g.name + "' given twice");
    sets.push_back(g);
  }
  std::unique_ptr<Traverser> binary;
  if (!tracer) binary = std::make_unique<Traverser>(tree, scene);
  const RayTracer& trav = tracer ? *tracer : *binary;
  const Aabb bounds = scene.bounds();
  if (!bounds.is_empty()) res.camera = make_camera(bounds, opt.rays);
  // The oracle answered a refused primary ray as a miss, so no secondary ray starts there.
  uint64_t seeds_refused = 0;
  if (!bounds.is_empty() && secondary) seeds_refused = count_refused(make_primary(bounds, opt.rays).rays);

  for (size_t k = 0; k < sets.size(); ++k) {
    const RaySet& s = sets[k];
    RaySetEval r;
    r.name = s.name;
    r.query = s.query;
    r.count = s.rays.size();
    r.given = k >= named;
    std::vector<Hit> hits(s.rays.size());
    std::vector<RayCounters> counters(s.rays.size());
    trav.trace_counted(s.rays, s.query, hits, counters, exec);
    std::vector<uint32_t> nt(counters.size()), tt(counters.size()), nv(counters.size()), lv(counters.size());
    for (size_t i = 0; i < counters.size(); ++i) {
      nt[i] = counters[i].node_tests;
      tt[i] = counters[i].tri_tests;
      nv[i] = counters[i].node_visits;
      lv[i] = counters[i].leaf_visits;
    }
    r.node_tests = summarize_counts(std::move(nt));
    r.tri_tests = summarize_counts(std::move(tt));
    r.node_visits = summarize_counts(std::move(nv));
    r.leaf_visits = summarize_counts(std::move(lv));
    if (trav.quantized()) {
      std::vector<uint32_t> go(counters.size());
      for (size_t i = 0; i < counters.size(); ++i) go[i] = counters[i].grid_only_entries;
      r.grid_only_entries = summarize_counts(std::move(go));
    }
    r.kernel = trav.kernel();
    r.hits = count_hits(hits);
    if (opt.keep_hits) r.answers = hits;  // the counting kernel's (the timed runs give the same bytes)
    if (r.count > 0) r.hit_fraction = double(r.hits) / double(r.count);
    Agreement a = agree_with_reference(scene, s.rays, s.query, hits, exec, oracle.get(), opt.brute_force_max, &tree);
    r.agree_with_reference = a.fraction;
    r.ties = a.ties;
    r.max_t_rel_diff = a.max_t_rel_diff;
    r.arbiter = a.arbiter;
    r.reference_kind = a.reference_kind;
    if (a.reference_kind == "embree") r.reference_refused = count_refused(s.rays);
    if (!r.given && ray_set_info(s.name).needs_primary_hits) r.seeds_refused = seeds_refused;
    r.disagreements = std::move(a.disagreements);

    // On the calling thread, but inside the arena: in the executor's float mode.
    r.time_single = time_runs(opt.timing_repeats, [&] { exec.run([&] { trav.trace(s.rays, s.query, hits); }); });
    r.time_all_threads = time_runs(opt.timing_repeats, [&] { trav.trace_parallel(s.rays, s.query, hits, exec); });
    r.time_ms = r.time_single.median_ms;
    r.mrays_per_s = mrays(r.count, r.time_single.median_ms);
    r.mrays_per_s_all_threads = mrays(r.count, r.time_all_threads.median_ms);
    if (opt.keep_counts) r.counters = std::move(counters);
    res.rays.push_back(std::move(r));
  }

  if (opt.embree_native) {
    res.embree_native.push_back(embree_eval(EmbreeQuality::Medium, sets, exec, opt, scene, res.embree_rejected_rays));
    if (opt.embree_high)
      res.embree_native.push_back(embree_eval(EmbreeQuality::High, sets, exec, opt, scene, res.embree_rejected_rays));
    for (const std::string& a : opt.embree_accels)
      res.embree_accels.push_back(
          embree_eval(EmbreeQuality::Medium, sets, exec, opt, scene, res.embree_rejected_rays, a, 3));
  }
  if (oracle) res.embree_rejected_rays += oracle->rejected();
  res.sets = std::move(sets);
  return res;
}

}  // namespace bvhlab
