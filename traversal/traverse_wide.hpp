// Single-ray traversal of wide trees (core/wide_tree.hpp): one ray against all 4 or 8
// child boxes of a node at once (Wald, Benthin, Boulos 2008, "Getting rid of packets";
// Fuetterling et al. 2017), children visited nearest first, the others pushed with their
// entry distance and culled against the closest hit when popped.
//
// Kernels (docs/layouts.md): `scalar`, the reference for any width, and SIMD kernels
// chosen at run time from the CPU's features: `sse4` (4 lanes; 8-wide nodes as two
// halves), `avx2` (8 lanes), `avx512` (8 lanes with mask registers). Every kernel runs
// the same loop with the same box arithmetic (the slab test of traversal/intersect.hpp,
// lane by lane: same roundings, no fused multiply-add, NaN handled as the scalar
// comparisons do) and the same watertight triangle test, so each gives the bytes of the
// scalar kernel, and every layout the closest hits of the binary kernel
// (traversal/traverse.hpp: the smallest (t, triangle index) wins, culling with
// kCullSlack).
//
// Counters per ray: node_visits (wide nodes entered), node_tests (child boxes tested,
// empty slots not counted), tri_tests, leaf_visits, and on quantized trees
// grid_only_entries (children entered that their exact boxes would have culled).
//
// Quantized trees (core/wide_tree.hpp, QuantNode) run the same loop with each plane
// decoded from its byte on the node's grid before the same slab arithmetic
// (traversal/detail/wide_lanes.hpp, QuantBox): every kernel, every width.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "core/executor.hpp"
#include "core/scene.hpp"
#include "core/wide_tree.hpp"
#include "traversal/traverse.hpp"

namespace bvhlab {

enum class Kernel { Scalar, Sse4, Avx2, Avx512 };
const char* to_string(Kernel k);
// Every kernel, slowest first (what a width has: available_kernels).
const std::vector<Kernel>& all_kernels();

// What this CPU runs (scalar always); a kernel's name for width W.
std::vector<Kernel> available_kernels(int width);
// `name` empty or "auto": the fastest available kernel for `width`; else that kernel,
// InputError if this CPU or width cannot run it (naming the ones it can).
Kernel pick_kernel(int width, const std::string& name);

// Everything a kernel reads; the triangles are copied in leaf order.
template <int W>
struct WideView {
  const WideNode<W>* nodes = nullptr;
  size_t node_count = 0;
  const Triangle* tris = nullptr;          // per triangle slot (padding: an unused zero triangle); null
                                           // where packs are set and the kernel reads them
  const TrianglePack4* packs = nullptr;    // per four slots, where the tree's pack is 4
  const uint32_t* ids = nullptr;
  // A quantized tree (WideTree::quantized): the nodes the kernels traverse; `nodes`
  // then holds the exact boxes, read only when counting (grid_only_entries).
  const QuantNode<W>* qnodes = nullptr;
  // Index leaves (WideTree::index_leaves): the scene's triangles, read through ids;
  // tris and packs are null.
  const Triangle* scene_tris = nullptr;
  uint32_t stack_size = 1;
  // Prefetch deferred children: pays where the tree does not fit the cache (the
  // 1.4M-triangle elephant: +10-15% on incoherent rays) and costs a few percent where
  // it does (sponza's 262k triangles), so only big trees do it (traverse_wide.cpp).
  bool prefetch = false;
};

// One kernel's batch entry: rays[0..n) into hits (and counters when not null).
template <int W>
using WideBatchFn = void (*)(const WideView<W>& v, const Ray* rays, size_t n, Query q, Hit* hits,
                             RayCounters* counters);

template <int W>
class WideTraverser final : public RayTracer {
 public:
  // Keeps a reference to `tree`; throws InternalError when a triangle slot is out of
  // range for `scene` or a child index is not above its parent's.
  WideTraverser(const WideTree<W>& tree, const Scene& scene, Kernel kernel);

  void trace(std::span<const Ray> rays, Query q, std::span<Hit> hits) const override;
  void trace_parallel(std::span<const Ray> rays, Query q, std::span<Hit> hits, Executor& exec) const override;
  void trace_counted(std::span<const Ray> rays, Query q, std::span<Hit> hits, std::span<RayCounters> counters,
                     Executor& exec) const override;
  std::string kernel() const override { return to_string(kernel_); }
  bool quantized() const override { return view_.qnodes != nullptr; }

  Hit closest_hit(const Ray& ray) const;
  Hit any_hit(const Ray& ray) const;

 private:
  Kernel kernel_;
  WideBatchFn<W> fn_ = nullptr;
  WideView<W> view_;
  std::vector<Triangle> tris_;
  std::vector<TrianglePack4> packs_;
};

// The kernels' entries (traversal/simd/*.cpp); call only what available_kernels lists.
namespace simd {
void trace_scalar4(const WideView<4>&, const Ray*, size_t, Query, Hit*, RayCounters*);
void trace_scalar8(const WideView<8>&, const Ray*, size_t, Query, Hit*, RayCounters*);
void trace_sse4_4(const WideView<4>&, const Ray*, size_t, Query, Hit*, RayCounters*);
void trace_sse4_8(const WideView<8>&, const Ray*, size_t, Query, Hit*, RayCounters*);
void trace_avx2_8(const WideView<8>&, const Ray*, size_t, Query, Hit*, RayCounters*);
void trace_avx512_8(const WideView<8>&, const Ray*, size_t, Query, Hit*, RayCounters*);
}  // namespace simd

}  // namespace bvhlab
