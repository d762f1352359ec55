// What `bvhlab eval` measures (docs/results-schema.md, `rays.<set>` and `embree_native`), as
// plain structs; the CLI turns them into JSON. One call per (scene, tree):
//
//  1. ray sets from the scene alone (traversal/rays.hpp; primary hits for the
//     secondary sets from Embree's native MEDIUM scene);
//  2. per set, the counting kernel (traversal/traverse.hpp) gives the hits and the
//     per-ray node_tests / tri_tests; these hits are checked against the reference
//     (traversal/reference.hpp: brute force up to brute_force_max triangles, else
//     Embree), every disagreement listed;
//  3. the timing kernel alone: single-threaded on the calling thread, and parallel
//     over rays on `threads` threads; one warm-up run, then the median of
//     `timing_repeats` runs (min and max kept, as the shared machines are noisy);
//  4. optionally Embree's own BVH on the same rays: build time (median of
//     `embree_build_runs` rtcCommitScene calls after the one that built the oracle,
//     run inside the executor's arena, so on `threads` threads too: Debian's Embree
//     schedules its builders on oneTBB) and Mrays/s with rtcIntersect1 /
//     rtcOccluded1, same repeats.
//
// Mrays/s = rays / time. p99 is the nearest-rank 99th percentile over the set's rays
// (the smallest count that at least 99% of the rays do not exceed). A set with zero
// rays (empty scene) reports zeros, agreement 1 and no hit fraction.
//
// Rays Embree refuses (embree_accepts: a component beyond 1.844e18 or not finite) are
// answered as misses wherever Embree answers: its own timings (whose rates then count
// the rays it traced, none when it refused all), the reference above 20k triangles,
// and the oracle of the primary hits the secondary sets start from. Each is counted
// per set; a refusal count is a pure function of the rays, so it is exact.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/embree_limits.hpp"
#include "core/executor.hpp"
#include "core/scene.hpp"
#include "core/tree.hpp"
#include "traversal/reference.hpp"
#include "traversal/rays.hpp"

namespace bvhlab {

struct EvalOptions {
  RaySetOptions rays;            // primary width/height, rays per hit, seed
  unsigned threads = 0;          // for the all-threads runs; 0 = every core
  bool embree_native = true;     // time Embree's own BVH on the same rays
  bool embree_high = false;      // ... at HIGH quality too (spatial splits), besides MEDIUM
  uint32_t timing_repeats = 5;   // >= 1
  uint32_t embree_build_runs = 3;  // 0: no build timing (the caller timed the builds)
  // Embree's triangle accelerators to time beside its default one (embree_accels():
  // bvh4.triangle4, qbvh8.triangle4i, ...), each at MEDIUM with the default flags:
  // EvalResult::embree_accels. Each takes at least 3 timed builds.
  std::vector<std::string> embree_accels;
  uint32_t brute_force_max = kBruteForceMaxTriangles;
  // Keep every ray's counters in RaySetEval::counters (heatmaps, the Python module);
  // off by default, as a set of a million rays holds 12 MB of them.
  bool keep_counts = false;
  // Keep every ray's answer in RaySetEval::answers (--hits-out, the Python module).
  bool keep_hits = false;
  // Sets the caller made (a ray file's rays, as kFileRaySet: traversal/ray_file.hpp),
  // traced after the named ones like them; they take no camera and no primary hits.
  std::vector<RaySet> given;
};

struct CountSummary {
  double mean = 0.0;
  double stddev = 0.0;  // over the rays of the set (population); leaf_visits' is LCV
  uint32_t p99 = 0;
  uint32_t max = 0;
};

// mean, standard deviation, nearest-rank 99th percentile and maximum of per-ray counts.
CountSummary summarize_counts(std::vector<uint32_t> v);

struct Timing {
  double median_ms = 0.0, min_ms = 0.0, max_ms = 0.0;
};

// The rule that marks a ray set's timings noisy (rays.<set>.timing_noisy): its slowest
// timed run took more than kNoisyTimingFactor times its fastest, on one thread or on
// all, or all threads traced slower than one. Runs whose median is under kNoisyMinMs
// are not judged: the timer and the scheduler are most of such a run.
inline constexpr double kNoisyTimingFactor = 1.5;
inline constexpr double kNoisyMinMs = 2.0;
// Why `single` and `all` (on `threads` threads) are noisy, one phrase each; empty: not.
std::vector<std::string> timing_noise(const Timing& single, const Timing& all, unsigned threads);

struct RaySetEval {
  std::string name;
  Query query = Query::ClosestHit;
  uint64_t count = 0;
  CountSummary node_tests, tri_tests, node_visits, leaf_visits;
  // Quantized layouts (RayTracer::quantized): child boxes entered that their exact
  // boxes would have culled (RayCounters::grid_only_entries).
  std::optional<CountSummary> grid_only_entries;
  std::string kernel;                        // the traversal kernel that ran (scalar, sse4, avx2, avx512)
  uint64_t hits = 0;
  std::optional<double> hit_fraction;        // hits / count; none for a set of no rays
  double agree_with_reference = 1.0;         // the same triangle, or an exact tie (reference.hpp)
  // Rays of this set the reference answered as misses because Embree refuses them (0
  // against brute force, which refuses nothing).
  uint64_t reference_refused = 0;
  // A set from the primary hits (RaySetInfo::needs_primary_hits: shadow, diffuse, ao):
  // primary rays the oracle refused, so no ray of this set starts at their hits (all of
  // them on scenes beyond Embree's range); 0 for the others (primary, random).
  uint64_t seeds_refused = 0;
  uint64_t ties = 0;                         // exact ties with the reference (reference.hpp)
  double max_t_rel_diff = 0.0;               // largest relative t difference where both name one triangle
  Arbitration arbiter;                       // the exact verdicts on the disagreements (reference.hpp)
  std::string reference_kind;                // "brute_force" or "embree"
  std::vector<Disagreement> disagreements;   // every ray that disagreed, in ray order
  double time_ms = 0.0;                      // single thread, median
  Timing time_single, time_all_threads;
  double mrays_per_s = 0.0;                  // single thread
  double mrays_per_s_all_threads = 0.0;
  // Per ray, in ray order (primary: row-major from the top-left pixel), when
  // EvalOptions::keep_counts; else empty.
  std::vector<RayCounters> counters;
  // Per ray, the counting kernel's answer, when EvalOptions::keep_hits; else empty.
  std::vector<Hit> answers;
  bool given = false;  // a set of EvalOptions::given (no camera, no primary hits)
};

struct EmbreeSetEval {
  std::string name;
  uint64_t count = 0;
  uint64_t refused = 0;  // rays embree_accepts refuses: answered as misses, never traced
  uint64_t hits = 0;
  Timing time_single, time_all_threads;
  // Rays Embree traced (count - refused) per second: a refused ray costs a check, not a
  // traversal, so counting it would inflate the rate. None when it refused every ray of
  // a non-empty set; 0 for an empty set, as for ours.
  std::optional<double> mrays_per_s = 0.0;
  std::optional<double> mrays_per_s_all_threads = 0.0;
  bool partly_refused() const { return refused > 0 && refused < count; }
};

struct EmbreeNativeEval {
  std::string quality;  // "medium" or "high"
  std::string accel = "default";  // the device's triangle accelerator (embree_accels())
  int64_t memory_bytes = 0;       // Embree's allocations for the scene (EmbreeScene::memory_bytes)
  std::string flags = "default";  // the scene flags timed: Embree's default (EmbreeFlags)
  double build_ms = 0.0;  // median
  Timing build;
  std::vector<EmbreeSetEval> rays;  // same order as EvalResult::rays
};

struct EvalResult {
  unsigned threads = 0;  // what the all-threads runs used
  uint32_t trace_runs = 0;  // timed runs per set and thread count (EvalOptions::timing_repeats)
  // The camera of primary and of the sets that start at its hits; none for a scene
  // without included triangles (no rays).
  std::optional<Camera> camera;
  std::vector<RaySetEval> rays;                   // in the order asked
  std::vector<EmbreeNativeEval> embree_native;    // empty unless options.embree_native
  std::vector<EmbreeNativeEval> embree_accels;    // options.embree_accels, in that order
  // Rays Embree would have asserted on (coordinates beyond 1.844e18: embree_accepts),
  // answered as misses by the Embree oracle, reference and timings; 0 for sane scenes.
  uint64_t embree_rejected_rays = 0;
  // The rays that were traced, set by set in the order asked, for checks that follow
  // (the exact verification): making secondary sets again would cost another Embree
  // build for their primary hits.
  std::vector<RaySet> sets;
};

// Embree's own BVH build (rtcCommitScene at `quality`) on `scene`: one warm-up build,
// then `runs` timed ones (>= 1), in `exec`'s arena. Fills quality and the build times.
EmbreeNativeEval embree_native_build(const Scene& scene, EmbreeQuality quality, Executor& exec, uint32_t runs);

// Throws InputError on an unknown ray-set name (listing the valid ones) or a repeated
// one, InternalError on a tree that does not fit the scene. `tracer`, when given, is
// what the rays are counted and timed with (a wide layout of `tree`,
// traversal/traverse_wide.hpp); else the binary kernel on `tree`.
EvalResult evaluate(const Scene& scene, const Tree& tree, const std::vector<std::string>& ray_sets,
                    const EvalOptions& options = {}, const RayTracer* tracer = nullptr);

}  // namespace bvhlab
