#include "measure/measure.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <variant>

#include "builders/builder.hpp"
#include "core/stats.hpp"
#include "core/error.hpp"
#include "core/tree_io.hpp"
#include "datasets/scenes.hpp"
#include "layouts/layout.hpp"
#include "measure/lod_report.hpp"
#include "metrics/epo.hpp"
#include "metrics/sah.hpp"
#include "metrics/wide_stats.hpp"
#include "traversal/eval.hpp"
#include "traversal/exact.hpp"
#include "traversal/ray_file.hpp"
#include "traversal/rays.hpp"
#include "traversal/traverse_wide.hpp"

namespace bvhlab {
namespace {

Json time_stats(std::vector<double> ms) {
  const MedianMinMax t = median_min_max(std::move(ms));
  return Json{{"median", t.median}, {"min", t.min}, {"max", t.max}};
}

Json timing_json(const Timing& t) { return Json{{"median", t.median_ms}, {"min", t.min_ms}, {"max", t.max_ms}}; }

// {slowest, fastest}: the rates of the slowest and the fastest run of `rays` in `t`
// (an object, so that the CSV has a column for each).
Json rate_range(uint64_t rays, const Timing& t) {
  auto rate = [&](double ms) { return ms > 0.0 ? Json(double(rays) / (ms * 1e3)) : Json(nullptr); };
  return Json{{"slowest", rate(t.max_ms)}, {"fastest", rate(t.min_ms)}};
}

// Adds timing_noisy (and timing_noise, the reasons) to a ray set's JSON.
void add_timing_noise(Json& j, const Timing& single, const Timing& all, unsigned threads) {
  const std::vector<std::string> why = timing_noise(single, all, threads);
  j["timing_noisy"] = !why.empty();
  if (!why.empty()) j["timing_noise"] = why;
}

Json optional_json(const std::optional<double>& x) { return x ? Json(*x) : Json(nullptr); }

Json vec3_json(Vec3 v) { return Json::array({v.x, v.y, v.z}); }

// Everything that decides the primary rays (traversal/rays.hpp has the formula).
Json camera_json(const std::optional<Camera>& c) {
  if (!c) return nullptr;
  Json j{{"name", to_string(c->kind)},
              {"eye", vec3_json(c->eye)},
              {"look_at", vec3_json(c->look_at)},
              {"forward", vec3_json(c->forward)},
              {"right", vec3_json(c->right)},
              {"up", vec3_json(c->up)},
              {"fov_deg", Json::array({camera_fov_x_deg(*c), camera_fov_y_deg(*c)})},
              {"image_plane",
               {{"distance", 1.0},
                {"center", Json::array({c->shift_x, c->shift_y})},
                {"half_width", double(c->tan_half_fov_y) * double(c->aspect)},
                {"half_height", c->tan_half_fov_y}}},
              {"width", c->width},
              {"height", c->height}};
  if (!c->pose.empty()) j["pose"] = c->pose;
  return j;
}

Json embree_native_json(const EmbreeNativeEval& e, unsigned threads) {
  Json j{{"quality", e.quality}, {"scene_flags", e.flags}, {"accel", e.accel}, {"threads", threads}};
  if (e.memory_bytes > 0) j["memory_bytes"] = e.memory_bytes;
  if (e.build.median_ms > 0.0) {
    j["build_ms"] = e.build_ms;
    j["build_time_ms"] = timing_json(e.build);
  }
  if (!e.rays.empty()) {
    Json er = Json::object();
    for (const EmbreeSetEval& s : e.rays)
      er[s.name] = {{"count", s.count},
                    {"refused", s.refused},
                    {"partly_refused", s.partly_refused()},
                    {"hits", s.hits},
                    {"mrays_per_s", optional_json(s.mrays_per_s)},
                    {"mrays_per_s_all_threads", optional_json(s.mrays_per_s_all_threads)},
                    {"time_ms_single", timing_json(s.time_single)},
                    {"time_ms_all_threads", timing_json(s.time_all_threads)}};
    for (const EmbreeSetEval& s : e.rays) {
      Json& r = er[s.name];
      if (s.mrays_per_s) {
        const uint64_t traced = s.count - s.refused;
        r["mrays_per_s_range"] = rate_range(traced, s.time_single);
        r["mrays_per_s_all_threads_range"] = rate_range(traced, s.time_all_threads);
      }
      add_timing_noise(r, s.time_single, s.time_all_threads, threads);
    }
    j["rays"] = std::move(er);
  }
  return j;
}

Json hit_json(const Hit& h) {
  if (!h.hit()) return nullptr;
  return Json{{"tri", h.tri}, {"t", h.t}, {"u", h.u}, {"v", h.v}};
}

}  // namespace

namespace {

// --hits-out: one set's answers to `path`; several sets' each to STEM.<set>.EXT beside it.
void write_hits(const std::string& path, const std::vector<RaySetEval>& sets) {
  namespace fs = std::filesystem;
  for (const RaySetEval& s : sets) {
    std::string file = path;
    if (sets.size() > 1) {
      const fs::path p(path);
      file = (p.parent_path() / (p.stem().string() + "." + s.name + (p.has_extension() ? p.extension().string() : ".npy")))
                 .string();
    }
    write_file_atomic(file, encode_hits_npy(s.answers));
  }
}

Json count_json(const CountSummary& c) {
  return Json{{"mean", c.mean}, {"stddev", c.stddev}, {"p99", c.p99}, {"max", c.max}};
}

Json ray_set_json(const RaySetEval& s, const EvalResult& r) {
  Json j = {{"count", s.count},
            {"query", query_name(s.query)},
            {"node_tests", count_json(s.node_tests)},
            {"tri_tests", count_json(s.tri_tests)},
            {"node_visits", count_json(s.node_visits)},
            {"leaf_visits", count_json(s.leaf_visits)},
            {"kernel", s.kernel},
            {"hits", s.hits},
            {"hit_fraction", optional_json(s.hit_fraction)},
            {"agree_with_reference", s.agree_with_reference},
            {"ties", s.ties},
            {"max_t_rel_diff", s.max_t_rel_diff},
            {"arbiter", {{"arbitrated", s.arbiter.arbitrated},
                         {"ours_right", s.arbiter.ours_right},
                         {"reference_right", s.arbiter.reference_right},
                         {"exact_tie", s.arbiter.exact_tie},
                         {"neither", s.arbiter.neither},
                         {"float_rounding", s.arbiter.float_rounding},
                         {"starts_on_surface", s.arbiter.starts_on_surface},
                         {"reference_refused", s.arbiter.reference_refused}}},
            {"reference", s.reference_kind},
            {"reference_refused", s.reference_refused},
            {"disagreements", s.disagreements.size()},
            {"time_ms", s.time_ms},
            {"time_ms_single", timing_json(s.time_single)},
            {"time_ms_all_threads", timing_json(s.time_all_threads)},
            {"mrays_per_s", s.mrays_per_s},
            {"mrays_per_s_all_threads", s.mrays_per_s_all_threads},
            {"mrays_per_s_range", rate_range(s.count, s.time_single)},
            {"mrays_per_s_all_threads_range", rate_range(s.count, s.time_all_threads)},
            {"trace_runs", r.trace_runs}};
  if (s.grid_only_entries) j["grid_only_entries"] = count_json(*s.grid_only_entries);
  add_timing_noise(j, s.time_single, s.time_all_threads, r.threads);
  if (s.given) return j;  // a ray file's set: no camera, no primary hits
  const RaySetInfo& info = ray_set_info(s.name);
  if (info.uses_camera) j["camera"] = camera_json(r.camera);
  if (info.needs_primary_hits) j["seeds_refused"] = s.seeds_refused;
  return j;
}

// Exact verification (traversal/exact.hpp) of a few sampled rays per set: the rays
// evaluate() traced, the sampled ones traced again through the tree. A disagreement
// here can be a float rounding (two triangles within an ulp of each other), so it is
// reported, not a failed run. Returns the disagreements found.
size_t add_exact(Json& rays, Json& debug, const Scene& scene, const Tree& tree, const EvalResult& r, uint32_t sample) {
  size_t wrong = 0;
  for (const RaySet& s : r.sets) {
    const ExactAgreement ea = verify_exact(scene, tree, s.rays, s.query, sample);
    rays[s.name]["agree_with_exact"] = ea.fraction;
    rays[s.name]["exact"] = {{"rays", ea.rays}, {"agreeing", ea.agreeing}, {"ties", ea.ties},
                             {"starts_on_surface", ea.starts_on_surface},
                             {"sample", "evenly strided: ray floor(i * count / rays), i = 0..rays-1"}};
    Json list = Json::array();
    for (const ExactDisagreement& d : ea.disagreements)
      list.push_back({{"ray", d.ray}, {"ours", hit_json(d.ours)}, {"exact_tri", d.exact == kNoHit ? Json(nullptr) : Json(d.exact)},
                      {"starts_on_surface", d.starts_on_surface}});
    debug[s.name + ".exact"] = std::move(list);
    wrong += ea.disagreements.size();
  }
  return wrong;
}

// docs/results-schema.md: embree_native {build_ms, quality, rays.<set>}; the first is
// MEDIUM, further qualities follow under "other". Where measure() timed the native
// builds already, only the rays are added.
void add_embree_native(Json& j, const EvalResult& r) {
  if (r.embree_native.empty()) return;
  Json accels = Json::array();
  for (const EmbreeNativeEval& e : r.embree_accels) accels.push_back(embree_native_json(e, r.threads));
  if (j.contains("embree_native")) {
    const Json traced = embree_native_json(r.embree_native[0], r.threads);
    j["embree_native"]["rays"] = traced["rays"];
    if (traced.contains("memory_bytes")) j["embree_native"]["memory_bytes"] = traced["memory_bytes"];
    if (!accels.empty()) j["embree_native"]["accels"] = std::move(accels);
    return;
  }
  j["embree_native"] = embree_native_json(r.embree_native[0], r.threads);
  Json other = Json::array();
  for (size_t k = 1; k < r.embree_native.size(); ++k) other.push_back(embree_native_json(r.embree_native[k], r.threads));
  if (!other.empty()) j["embree_native"]["other"] = std::move(other);
  if (!accels.empty()) j["embree_native"]["accels"] = std::move(accels);
}

Json sah_json(const SahResult& s) {
  return Json{{"cost", s.cost},
              {"ct", s.ct},
              {"ci", s.ci},
              {"normalization", "root_area"},
              {"expected_box_tests", s.expected_box_tests},
              {"expected_tri_tests", s.expected_tri_tests}};
}

Json layout_json(const Layout& l, const LayoutStats& st, double collapse_ms) {
  Json j = {{"name", l.name},
            {"width", st.width},
            {"collapse", l.config.collapse},
            {"config", l.resolved},
            {"nodes", st.nodes},
            {"leaves", st.leaves},
            {"fill_rate", st.fill_rate},
            {"memory_bytes", st.memory_bytes},
            {"inner_bytes", st.inner_bytes},
            {"leaf_bytes", st.leaf_bytes},
            {"sah", sah_json(st.sah)},
            {"collapse_ms", collapse_ms}};
  if (st.quantized)
    j["grid"] = {{"sah_exact", sah_json(st.sah_exact)},
                 {"area_ratio", st.grid_area_ratio},
                 {"mean_area_increase", st.grid_mean_area_increase}};
  return j;
}

// The tracer of a wide layout (null for bvh2) and the result's `layout` block.
struct LayoutTracer {
  std::variant<std::monostate, WideTree<4>, WideTree<8>> tree;
  std::unique_ptr<RayTracer> tracer;
};

LayoutTracer make_layout(Json& j, const Scene& scene, const Tree& tree, const EvalSpec& spec, unsigned threads, float ct,
                         float ci) {
  const Layout l = Layout::parse(spec.layout);
  LayoutTracer out;
  if (l.binary()) {
    if (!spec.kernel.empty() && spec.kernel != "auto" && spec.kernel != "scalar") {
      std::string all;
      bool known = false;
      for (Kernel k : all_kernels()) {
        all += std::string(all.empty() ? "" : ", ") + to_string(k);
        known |= spec.kernel == to_string(k);
      }
      if (!known) throw InputError("kernel '" + spec.kernel + "': unknown; kernels: " + all);
      throw InputError("kernel '" + spec.kernel + "': layout " + l.name +
                       " has the scalar kernel only (the SIMD kernels trace the wide layouts: --layout bvh4 or bvh8)");
    }
    j["layout"] = layout_json(l, binary_layout_stats(tree, ct, ci), 0.0);
    return out;
  }
  const Kernel k = pick_kernel(int(l.config.width), spec.kernel);
  Executor exec(threads);
  const auto t0 = std::chrono::steady_clock::now();
  AnyWideTree wide = wide_layout_tree(scene, tree, l, exec);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  j["layout"] = wide_layout_json(l, wide, ct, ci, ms);
  std::visit(
      [&](auto& w) {
        constexpr int W = std::decay_t<decltype(w)>::kWidth;
        auto& kept = out.tree.template emplace<WideTree<W>>(std::move(w));
        out.tracer = std::make_unique<WideTraverser<W>>(kept, scene, k);
      },
      wide);
  return out;
}

}  // namespace

AnyWideTree wide_layout_tree(const Scene& scene, const Tree& tree, const Layout& l, Executor& exec) {
  return l.make(tree, scene, exec);
}

Json wide_layout_json(const Layout& l, const AnyWideTree& wide, float ct, float ci, double collapse_ms) {
  return std::visit([&](const auto& w) { return layout_json(l, wide_stats(w, ct, ci), collapse_ms); }, wide);
}

void add_evaluation(Json& j, const Scene& scene, const Tree& tree, const EvalSpec& spec, unsigned threads, float ct,
                    float ci, EvalResult* kept) {
  if (spec.epo) {
    Executor exec(threads);
    const auto t0 = std::chrono::steady_clock::now();
    const EpoResult e = exec.run([&] { return epo_cost(tree, scene, ct, ci); });
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    j["epo"] = {{"cost", e.cost}, {"inner", e.inner}, {"leaf", e.leaf}, {"ct", e.ct}, {"ci", e.ci}, {"time_ms", ms}};
  }
  if (spec.rays.empty() && !spec.file_rays) {
    if (spec.layout != "bvh2") make_layout(j, scene, tree, spec, threads, ct, ci);  // the layout block alone
    return;
  }
  // Before the rays: a heatmap that would replace another source's costs no tracing.
  if (!spec.heatmap.dir.empty())
    check_heatmap_source(spec.heatmap,
                         {scene.name, hash_hex(scene_hash(scene)), j.at("pipeline").get<std::string>(), spec.heatmap.tree,
                          spec.layout, camera_label(spec.camera, spec.camera_pose), spec.width, spec.width});
  const LayoutTracer lt = make_layout(j, scene, tree, spec, threads, ct, ci);
  EvalOptions eo;
  eo.rays.width = eo.rays.height = spec.width;
  eo.rays.camera = spec.camera;
  eo.rays.pose = spec.camera_pose;
  eo.threads = threads;
  eo.timing_repeats = spec.trace_runs;
  eo.embree_native = spec.embree_native;
  eo.embree_accels = spec.embree_accels;
  if (j.contains("embree_native")) eo.embree_build_runs = 0;  // measure() timed them
  eo.keep_counts = !spec.heatmap.dir.empty() || kept != nullptr;
  eo.keep_hits = !spec.hits_out.empty() || kept != nullptr;
  if (spec.file_rays) eo.given.push_back(*spec.file_rays);
  EvalResult r = evaluate(scene, tree, spec.rays, eo, spec.tracer ? spec.tracer : lt.tracer.get());

  Json rays = Json::object(), debug = Json::object();
  // Brute force uses our own intersection test, so any difference from it is a
  // traversal bug; Embree's triangle test is another one, so a difference from it is a
  // bvhlab error only where the exact arbiter (reference.hpp) finds Embree, or neither,
  // right.
  size_t wrong = 0, arbitrated = 0, disagreeing_brute = 0;
  for (const RaySetEval& s : r.rays) {
    rays[s.name] = ray_set_json(s, r);
    if (s.reference_kind == "brute_force") disagreeing_brute += s.disagreements.size();
    wrong += s.arbiter.bvhlab_wrong();
    arbitrated += s.arbiter.arbitrated - s.arbiter.exact_tie;
    Json list = Json::array();
    for (const Disagreement& d : s.disagreements)
      list.push_back({{"ray", d.ray}, {"ours", hit_json(d.ours)}, {"reference", hit_json(d.reference)},
                      {"verdict", to_string(d.verdict)}});
    debug[s.name] = std::move(list);
  }
  // Each warning names the configuration (a run prints one per configuration) and how
  // to list the rays where it is printed; on a terminal it starts its own line, over a
  // progress line (`run`'s) that the next update redraws.
  const std::string pipeline = j.at("pipeline").get<std::string>();
  const std::string where = scene.name + " (" +
                            (pipeline.rfind("file:", 0) == 0 ? "tree " + pipeline.substr(5) : "pipeline " + pipeline) +
                            ", layout " + spec.layout + "; " +
                            (spec.debug_out.empty() ? "list them with " + spec.debug_hint : "listed in " + spec.debug_out) +
                            ")";
  auto warn = [&](const std::string& what) {
    std::cerr << (::isatty(STDERR_FILENO) ? "\r\033[K" : "") << "bvhlab: warning: " << what << where << "\n";
  };
  if (spec.exact_rays > 0 && !r.rays.empty())
    if (const size_t wrong = add_exact(rays, debug, scene, tree, r, spec.exact_rays); wrong && !spec.quiet)
      warn(std::to_string(wrong) + " sampled ray(s) disagree with the exact (CGAL) closest hit on ");
  j["rays"] = std::move(rays);
  add_embree_native(j, r);
  if (!spec.heatmap.dir.empty()) {
    const auto p = std::find_if(r.rays.begin(), r.rays.end(), [](const RaySetEval& s) { return s.name == "primary"; });
    if (p == r.rays.end()) throw InternalError("add_evaluation: heatmaps asked without the primary rays");
    write_heatmaps(spec.heatmap, j, spec.layout, p->counters);
  }
  if (!spec.debug_out.empty()) write_json(spec.debug_out, Json{{"scene", scene.name}, {"disagreements", debug}});
  if (!spec.hits_out.empty()) write_hits(spec.hits_out, r.rays);
  // One line for every noisy timing of the configuration, ours and Embree's.
  std::string noisy;
  auto note_noise = [&](const std::string& who, const Json& sets) {
    for (const auto& [name, s] : sets.items())
      if (s.value("timing_noisy", false))
        for (const Json& why : s["timing_noise"])
          noisy += (noisy.empty() ? "" : "; ") + who + name + " " + why.get<std::string>();
  };
  note_noise("", j["rays"]);
  if (j.contains("embree_native") && j["embree_native"].contains("rays")) note_noise("Embree's ", j["embree_native"]["rays"]);
  if (!noisy.empty() && !spec.quiet)
    std::cerr << (::isatty(STDERR_FILENO) ? "\r\033[K" : "") << "bvhlab: warning: noisy timings (marked "
              << "rays.<set>.timing_noisy; more runs with " << spec.trace_runs_hint << "): " << noisy << " on "
              << scene.name << " (" << (pipeline.rfind("file:", 0) == 0 ? "tree " + pipeline.substr(5) : "pipeline " + pipeline)
              << ", layout " << spec.layout << ")\n";
  if (disagreeing_brute) j["valid_hits"] = false;
  if (disagreeing_brute && !spec.quiet)
    warn(std::to_string(disagreeing_brute) + " ray(s) disagree with brute force (bvhlab's own triangle test: a traversal bug) on ");
  else if (wrong && !spec.quiet)
    warn(std::to_string(wrong) + " of " + std::to_string(arbitrated) +
         " ray(s) that differ from the reference are wrong by the exact (CGAL) closest hit on ");
  if (kept) *kept = std::move(r);
}

std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> v;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) v.push_back(item);
  return v;
}

void add_tree_metrics(Json& j, const Scene&, const Tree& tree, float ct, float ci) {
  const SahResult sah = sah_cost(tree, ct, ci);
  j["tree"] = tree_json(tree);
  j["sah"] = sah_json(sah);
}

Json embree_native_builds(const Scene& scene, unsigned threads, unsigned runs) {
  Executor exec(threads);
  Json j = embree_native_json(embree_native_build(scene, EmbreeQuality::Medium, exec, runs), exec.threads());
  j["build_runs"] = std::max(1u, runs);
  Json high = embree_native_json(embree_native_build(scene, EmbreeQuality::High, exec, runs), exec.threads());
  high["build_runs"] = std::max(1u, runs);
  j["other"] = Json::array({std::move(high)});
  return j;
}

namespace {

// The timings of a pipeline's runs: whole runs, each stage, and the parts a stage timed
// itself (in the order it first reported them).
struct BuildTimes {
  std::vector<double> total;
  std::vector<std::vector<double>> stages;                                        // [stage][run]
  std::vector<std::vector<std::pair<std::string, std::vector<double>>>> parts;  // [stage][part][run]

  void add(double ms, const std::vector<StageTime>& st) {
    total.push_back(ms);
    stages.resize(st.size());
    parts.resize(st.size());
    for (size_t k = 0; k < st.size(); ++k) {
      stages[k].push_back(st[k].ms);
      for (const auto& [name, part_ms] : st[k].parts) {
        auto it = std::find_if(parts[k].begin(), parts[k].end(), [&](const auto& p) { return p.first == name; });
        if (it == parts[k].end()) it = parts[k].insert(parts[k].end(), {name, {}});
        it->second.push_back(part_ms);
      }
    }
  }

  // build.stages, and build.embree_call_ms where the builder timed Embree's call: what
  // choosing Embree costs a user, who then traces Embree's nodes and never needs our
  // conversion. Per stage, so that a pass can be judged apart from its builder.
  void write(Json& build, const std::vector<std::string>& names) const {
    Json out = Json::array();
    for (size_t k = 0; k < names.size() && k < stages.size(); ++k) {
      Json st{{"stage", names[k]}, {"time_ms", time_stats(stages[k])}};
      if (!parts[k].empty()) {
        st["parts"] = Json::object();
        for (const auto& [name, ms] : parts[k]) st["parts"][name] = time_stats(ms);
      }
      if (k == 0 && st.contains("parts") && st["parts"].contains(kEmbreeCallPart))
        build["embree_call_ms"] = st["parts"][kEmbreeCallPart];
      out.push_back(std::move(st));
    }
    build["stages"] = out;
  }
};

}  // namespace

Measured measure(const MeasureSpec& spec, const Scene& scene, const Scene* refit_to) {
  const Pipeline pipeline = Pipeline::parse(spec.pipeline);
  const bool refit = pipeline.needs_target_scene();
  if (refit && !refit_to)
    throw InputError(spec.pipeline_option + " " + spec.pipeline + ": the refit pass needs " + spec.refit_option +
                     " (the scene to refit the tree to)");
  if (!refit && refit_to)
    throw InputError(spec.refit_option + " " + refit_to->name + " given, but the pipeline " + spec.pipeline +
                     " has no refit pass");
  const Scene& final_scene = refit ? *refit_to : scene;

  Executor exec(spec.threads);
  const BuildInput input = make_build_input(scene);

  Measured m;
  BuildTimes times;
  const unsigned total = spec.runs > 1 ? spec.runs + 1 : 1;  // the first of several is a warm-up
  const uint64_t hash = scene_hash(final_scene);
  for (unsigned r = 0; r < total; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<StageTime> st;
    Tree t = pipeline.run(scene, input, exec, refit_to, &st);
    if (total == 1 || r > 0)
      times.add(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count(), st);
    std::string b = encode_tree(t, final_scene.triangle_count(), hash);
    if (r == 0) {
      m.tree = std::move(t);
      m.tree_bytes = std::move(b);
    } else if (b != m.tree_bytes) {
      throw RunFailed(spec.pipeline + " on " + scene.name + ": run " + std::to_string(r + 1) +
                      " built a different tree than run 1 (nondeterministic builder)");
    }
  }
  m.violations = check_tree(m.tree, final_scene, pipeline.common().max_leaf_size);
  m.common = pipeline.common();

  Json& j = m.result;
  j["schema"] = kResultSchema;
  j["tool"] = tool_json(exec);
  j["scene"] = scene_json(final_scene);
  if (auto lod = lod_json(final_scene, exec)) j["scene"]["lod"] = std::move(*lod);  // @lod=R scenes only
  j["pipeline"] = spec.pipeline;
  // A refit result is on the target scene; the tree was built on another one.
  if (refit) j["refit"] = {{"built_on", scene.name}, {"built_on_hash", hash_hex(scene_hash(scene))}};
  j["config"] = pipeline.resolved_config();
  j["build"] = {{"time_ms", time_stats(times.total)},
                {"runs", times.total.size()},
                {"threads", exec.threads()},
                {"memory_bytes", tree_memory_bytes(m.tree)},
                {"peak_rss_bytes", peak_rss_bytes()}};
  times.write(j["build"], pipeline.stage_names());
  add_tree_metrics(j, final_scene, m.tree, pipeline.common().ct, pipeline.common().ci);
  // Embree's production BVH (rtcCommitScene, the tree Embree itself traces) built on the
  // same scene as many times, so its cost is on the same page as the builders'.
  if (spec.eval.embree_native)
    j["embree_native"] = spec.native_builds ? *spec.native_builds : embree_native_builds(final_scene, exec.threads(), spec.runs);
  j["valid"] = m.violations.empty();
  if (!m.violations.empty()) {
    j["violations"] = m.violations;
    return m;  // rays through an invalid tree would measure a bug
  }
  if (!spec.eval.rays.empty() || spec.eval.epo || spec.eval.layout != "bvh2") add_evaluation(j, final_scene, m.tree, spec.eval, exec.threads(), pipeline.common().ct, pipeline.common().ci);
  j["build"]["peak_rss_bytes"] = peak_rss_bytes();
  return m;
}

}  // namespace bvhlab

namespace bvhlab {

void EvalRun::throw_if_invalid(const std::string& what) const {
  if (!violations.empty())
    throw RunFailed(what + ": the tree violates " + std::to_string(violations.size()) +
                    " invariant(s); not tracing rays through it");
}

void EvalRun::throw_if_hits_disagree(const std::string& scene) const {
  if (result.value("valid_hits", true) == false) throw RunFailed(scene + ": traversal disagrees with the reference");
}

EvalRun eval_tree(const Scene& scene, const Tree& tree, const std::string& pipeline, const Json& tree_name,
                  const EvalSpec& spec, unsigned threads, float ct, float ci, EvalResult* kept) {
  EvalRun run;
  run.violations = check_tree(tree, scene);
  Executor exec(threads);
  Json& j = run.result;
  j["schema"] = kResultSchema;
  j["tool"] = tool_json(exec);
  j["scene"] = scene_json(scene);
  if (auto lod = lod_json(scene, exec)) j["scene"]["lod"] = std::move(*lod);  // @lod=R scenes only
  j["pipeline"] = pipeline;
  j["config"] = Json{{"tree", tree_name}, {"ct", ct}, {"ci", ci}};
  j["build"] = {{"time_ms", {{"median", 0.0}, {"min", 0.0}, {"max", 0.0}}},
                {"runs", 0},
                {"threads", exec.threads()},
                {"memory_bytes", tree_memory_bytes(tree)}};
  add_tree_metrics(j, scene, tree, ct, ci);
  j["valid"] = run.violations.empty();
  if (!run.violations.empty()) {
    j["violations"] = run.violations;
    return run;
  }
  add_evaluation(j, scene, tree, spec, exec.threads(), ct, ci, kept);
  j["build"]["peak_rss_bytes"] = peak_rss_bytes();
  return run;
}

}  // namespace bvhlab
