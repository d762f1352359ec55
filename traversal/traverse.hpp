// Single-ray traversal of the common binary tree (core/tree.hpp): closest hit with
// front-to-back child order and t-max culling, and any hit with early exit for shadow
// and AO rays. The classic stack-based depth-first loop (e.g. Wald, Boulos, Shirley
// 2007; Meister et al. 2021 survey, section 6): at an inner node both child boxes are
// tested, the nearer child is visited next and the farther one pushed with its entry
// distance, which is compared again against the closest hit when popped.
//
// Two kernels, one code path (template on Count): the counting kernel records per ray
// `node_tests` (ray-box tests, the root's included) and `tri_tests` (ray-triangle
// tests); the timing kernel compiles the counters away.
//
// Determinism: the closest hit is the smallest (t, triangle index) pair over all
// triangles whose watertight test (traversal/intersect.hpp) accepts t in [tmin, tmax].
// t is computed from the ray and triangle alone and boxes are culled only when their
// entry distance is beyond the current hit by more than the rounding slack
// kCullSlack (intersect.hpp), so every valid tree, and the brute-force reference,
// return the same triangle for the same ray. The any-hit query
// returns some hit in [tmin, tmax], which one depends on the tree.
//
// The stack is a fixed-size array per ray, sized from the tree's depth (a path from
// the root holds at most one deferred sibling per level), and every query starts with
// an empty one (madmann91/bvh's any-hit was measured to return with a dirty stack).
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "core/executor.hpp"
#include "core/scene.hpp"
#include "core/tree.hpp"
#include "traversal/intersect.hpp"

namespace bvhlab {

struct RayCounters {
  uint32_t node_tests = 0;   // ray-box tests
  uint32_t tri_tests = 0;    // ray-triangle tests
  uint32_t node_visits = 0;  // inner nodes entered (binary: the nodes whose two child boxes were tested)
  uint32_t leaf_visits = 0;  // leaves whose triangles were tested (their spread over rays is LCV)
  // Quantized layouts: child boxes entered that the exact boxes would have culled (the
  // grid's rounding outward); 0 elsewhere.
  uint32_t grid_only_entries = 0;
};

enum class Query { ClosestHit, AnyHit };

// What evaluate() traces with: the binary kernel below or a wide one
// (traversal/traverse_wide.hpp). Batches; hits.size() (and counters.size()) must equal
// rays.size().
class RayTracer {
 public:
  virtual ~RayTracer() = default;
  // Timing kernel on the calling thread only.
  virtual void trace(std::span<const Ray> rays, Query q, std::span<Hit> hits) const = 0;
  // Timing kernel, parallel over rays in `exec`'s arena.
  virtual void trace_parallel(std::span<const Ray> rays, Query q, std::span<Hit> hits, Executor& exec) const = 0;
  // Counting kernel, parallel over rays (counts are per ray, so the result does not
  // depend on the thread count); counters are overwritten.
  virtual void trace_counted(std::span<const Ray> rays, Query q, std::span<Hit> hits,
                             std::span<RayCounters> counters, Executor& exec) const = 0;
  // The kernel's name in results: scalar, sse4, avx2, avx512.
  virtual std::string kernel() const = 0;
  // Whether it traverses quantized boxes (its counters then count grid_only_entries).
  virtual bool quantized() const { return false; }
};

class Traverser final : public RayTracer {
 public:
  // Keeps a reference to `tree` (nodes) and copies the referenced triangles in
  // reference order, so leaves read consecutive memory. `tree` must outlive this.
  // Throws InternalError when a reference is out of range for `scene`.
  Traverser(const Tree& tree, const Scene& scene);

  // Timing kernel, one ray.
  Hit closest_hit(const Ray& ray) const;
  Hit any_hit(const Ray& ray) const;
  // Counting kernel, one ray; adds to `c` (does not reset it).
  Hit closest_hit(const Ray& ray, RayCounters& c) const;
  Hit any_hit(const Ray& ray, RayCounters& c) const;

  void trace(std::span<const Ray> rays, Query q, std::span<Hit> hits) const override;
  void trace_parallel(std::span<const Ray> rays, Query q, std::span<Hit> hits, Executor& exec) const override;
  void trace_counted(std::span<const Ray> rays, Query q, std::span<Hit> hits,
                     std::span<RayCounters> counters, Executor& exec) const override;
  std::string kernel() const override { return "scalar"; }

  uint32_t max_depth() const { return max_depth_; }

  struct StackEntry {
    uint32_t node;
    float tnear;
  };

 private:
  template <bool Count, bool AnyHit>
  Hit trace_one(const Ray& ray, RayCounters* c, StackEntry* stack) const;
  template <bool Count>
  void trace_range(std::span<const Ray> rays, Query q, std::span<Hit> hits, RayCounters* counters) const;
  template <class F>
  void with_stack(F&& f) const;

  const Node* nodes_ = nullptr;
  size_t node_count_ = 0;
  std::vector<Triangle> tris_;  // tris_[k] = scene triangle refs[k]
  std::vector<uint32_t> ids_;   // refs
  uint32_t max_depth_ = 0;
  uint32_t stack_size_ = 1;
};

}  // namespace bvhlab
