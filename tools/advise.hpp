// `bvhlab advise SCENE --rays N`: which pipeline minimizes build + trace time for a
// ray budget. Measures each candidate on a sample (a 64x64 primary set or the set
// derived from it) and extrapolates linearly:
//   total(N) = build_ms + N * ns_per_ray * 1e-6
// where build_ms is the median of a few builds on `threads` threads and ns_per_ray
// the median single-thread time per ray of our timing kernel (traversal/traverse.hpp).
// The prediction is for a single-threaded tracer; a tracer on T threads would divide
// the second term by at most T. The lower envelope of these lines gives the crossovers
// ("lbvh wins below 2.1M rays, binned_sah+treelet above"). docs/lod-and-advise.md.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/scene.hpp"
#include "measure/report.hpp"

namespace bvhlab {

inline constexpr const char* kAdviceSchema = "bvhlab.advice/1";

struct AdviseOptions {
  std::string ray_set = "primary";  // any of ray_set_names()
  uint32_t sample_width = 64;       // the sample is this primary set (or derived from it)
  unsigned threads = 0;             // build threads; 0 = all cores
  uint32_t build_runs = 3;          // timed builds after a warm-up (1 when a build takes > 1 s)
  uint32_t min_trace_repeats = 5;   // timed traces of the sample, more until kMinTraceMs total
  std::vector<std::string> pipelines;  // empty: default_advise_pipelines()
  bool cache = true;                // reuse measurements in cache_dir()/advise
};

// The registry's builders plus lbvh+treelet and binned_sah+treelet. sweep_sah and
// embree_high are left out above kAdviseSlowMaxTriangles (seconds per build there,
// and never the cheapest) unless `all`.
inline constexpr uint32_t kAdviseSlowMaxTriangles = 200'000;
std::vector<std::string> default_advise_pipelines(const Scene& scene, bool all, std::vector<std::string>* skipped);

struct PipelineCost {
  std::string pipeline;
  double build_ms = 0.0, build_min_ms = 0.0, build_max_ms = 0.0;  // median, min, max
  uint32_t build_runs = 0;
  double ns_per_ray = 0.0, ns_per_ray_min = 0.0, ns_per_ray_max = 0.0;
  uint64_t sample_rays = 0;
  bool cached = false;
};

// Measures every pipeline (InputError on a bad pipeline or ray set, before anything
// is built). A scene with no included triangles is an InputError.
std::vector<PipelineCost> measure_costs(const Scene& scene, const AdviseOptions& options);

struct RankedPipeline {
  PipelineCost cost;
  double total_ms = 0.0;
};
struct Crossover {
  std::string below, above;  // `below` wins for fewer rays than `rays`, `above` for more
  double rays = 0.0;
};
struct Advice {
  uint64_t rays = 0;
  std::vector<RankedPipeline> ranking;  // by total_ms, ascending (ties: smaller ns_per_ray)
  std::vector<Crossover> crossovers;    // along the lower envelope, ascending in rays
  // Pipelines faster per ray than the envelope's current one by less than the noise
  // (their min-max ranges of ns/ray overlap): no crossover is claimed, they tie.
  std::vector<std::pair<std::string, std::string>> ties;  // (current, the tied one)
  std::string first;  // where the envelope starts: the cheapest build
};

inline double predicted_total_ms(const PipelineCost& c, double rays) { return c.build_ms + rays * c.ns_per_ray * 1e-6; }
Advice rank(const std::vector<PipelineCost>& costs, uint64_t rays);

// "2100000", "2.1M", "500k", "1G" -> rays. InputError naming `what` otherwise.
uint64_t parse_ray_count(const std::string& text, const std::string& what);

struct AdviseCliOptions {
  std::string scene;
  std::string rays;
  AdviseOptions options;
  std::string pipelines;  // comma-separated; empty: the default set
  bool all = false;
  std::string json_out;
  bool quiet = false;
};
int cmd_advise(const AdviseCliOptions& o);

Json advice_json(const Scene& scene, const AdviseOptions& options, const Advice& advice,
                 const std::vector<std::string>& skipped);

}  // namespace bvhlab
