// Wide-tree traversal: the kernel dispatch and the batch drivers; see traverse_wide.hpp.
// The kernels are in traversal/simd/, one file per instruction set, each compiled for
// its ISA by a target pragma and called only after the CPU says it has that ISA.
#include "traversal/traverse_wide.hpp"

#include <algorithm>

#include "core/error.hpp"
#include "core/parallel.hpp"

namespace bvhlab {

const char* to_string(Kernel k) {
  switch (k) {
    case Kernel::Scalar: return "scalar";
    case Kernel::Sse4: return "sse4";
    case Kernel::Avx2: return "avx2";
    case Kernel::Avx512: return "avx512";
  }
  return "?";
}

namespace {

// Trees above this prefetch deferred children (WideView::prefetch). A fixed size, not
// the cache the C library reports: on this project's EPYC VMs sysconf says 508 MiB of
// L3 for the package while a core complex has 32-96 MiB, and the measured turn-over
// lies between sponza's 14 MiB tree (prefetch costs 3-5%) and the elephant's 100 MiB
// (prefetch gains 10-15%).
constexpr size_t kPrefetchTreeBytes = size_t(32) << 20;

bool cpu_has(Kernel k) {
  __builtin_cpu_init();
  switch (k) {
    case Kernel::Scalar: return true;
    case Kernel::Sse4: return __builtin_cpu_supports("sse4.1");
    case Kernel::Avx2: return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
    case Kernel::Avx512:
      return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("fma");
  }
  return false;
}

// Which kernels exist for a width, slowest first.
std::vector<Kernel> kernels_for(int width) {
  if (width == 4) return {Kernel::Scalar, Kernel::Sse4};
  if (width == 8) return all_kernels();
  return {Kernel::Scalar};
}

template <int W>
WideBatchFn<W> batch_fn(Kernel k) {
  if constexpr (W == 4) {
    return k == Kernel::Sse4 ? simd::trace_sse4_4 : simd::trace_scalar4;
  } else {
    switch (k) {
      case Kernel::Sse4: return simd::trace_sse4_8;
      case Kernel::Avx2: return simd::trace_avx2_8;
      case Kernel::Avx512: return simd::trace_avx512_8;
      default: return simd::trace_scalar8;
    }
  }
}

}  // namespace

const std::vector<Kernel>& all_kernels() {
  static const std::vector<Kernel> all{Kernel::Scalar, Kernel::Sse4, Kernel::Avx2, Kernel::Avx512};
  return all;
}

std::vector<Kernel> available_kernels(int width) {
  std::vector<Kernel> out;
  for (Kernel k : kernels_for(width))
    if (cpu_has(k)) out.push_back(k);
  return out;
}

Kernel pick_kernel(int width, const std::string& name) {
  const std::vector<Kernel> avail = available_kernels(width);
  // On AVX-512 machines the 8-lane work fits in 256-bit registers either way; the AVX2
  // kernel is the default there too: the AVX-512 one measured the same or 1-3% slower
  // (docs/layouts.md, Measurements).
  if (name.empty() || name == "auto") {
    Kernel best = avail.back();
    if (best == Kernel::Avx512) best = Kernel::Avx2;
    return best;
  }
  std::string names;
  for (Kernel k : avail) names += std::string(names.empty() ? "" : ", ") + to_string(k);
  for (Kernel k : kernels_for(width))
    if (name == to_string(k)) {
      if (!cpu_has(k))
        throw InputError("kernel '" + name + "': this CPU lacks its instructions; for width " + std::to_string(width) +
                         " it runs: " + names);
      return k;
    }
  std::string all;
  for (Kernel k : kernels_for(width)) all += std::string(all.empty() ? "" : ", ") + to_string(k);
  throw InputError("kernel '" + name + "': unknown for width " + std::to_string(width) + "; kernels: " + all +
                   " (this CPU: " + names + ")");
}

template <int W>
WideTraverser<W>::WideTraverser(const WideTree<W>& tree, const Scene& scene, Kernel kernel) : kernel_(kernel) {
  BVHLAB_CHECK(cpu_has(kernel));
  fn_ = batch_fn<W>(kernel);
  for (uint32_t id : tree.refs)
    if (id != kEmptySlot) BVHLAB_CHECK_LT(id, scene.triangle_count());
  // Padding after a leaf reads as an unused zero triangle.
  auto triangle = [&](uint32_t id) { return id == kEmptySlot ? Triangle{} : scene.triangles[id]; };
  // The SIMD kernels read a tree's packs and never its triangle array, so only the
  // scalar kernel, or a tree without packs, gets one (36 B per slot more otherwise).
  // Index leaves have neither: every kernel reads the scene's triangles.
  const bool packs = tree.pack == 4 && !tree.index_leaves;
  if (tree.index_leaves) {
    BVHLAB_CHECK_EQ(tree.pack, 4u);
    view_.scene_tris = scene.triangles.data();
  } else if (!packs || fn_ == batch_fn<W>(Kernel::Scalar)) {
    tris_.reserve(tree.refs.size());
    for (uint32_t id : tree.refs) tris_.push_back(triangle(id));
  }
  if (packs) {
    BVHLAB_CHECK_EQ(tree.refs.size() % 4, size_t(0));
    packs_.resize(tree.refs.size() / 4);
    for (size_t q = 0; q < packs_.size(); ++q)
      for (int lane = 0; lane < 4; ++lane) {
        const uint32_t id = tree.refs[4 * q + size_t(lane)];
        const Triangle t = triangle(id);
        const float* f = &t.v0.x;
        for (int k = 0; k < 9; ++k) packs_[q].v[k][lane] = f[k];
        packs_[q].id[lane] = id;
      }
  }
  // Depth (the stack holds at most W-1 deferred children per level) and the structural
  // facts the loop relies on.
  uint32_t max_depth = 0;
  std::vector<uint32_t> depth(tree.nodes.size(), 0);
  for (size_t i = 0; i < tree.nodes.size(); ++i) {
    const WideNode<W>& n = tree.nodes[i];
    max_depth = std::max(max_depth, depth[i]);
    for (int s = 0; s < W; ++s) {
      if (n.empty(s)) continue;
      if (n.is_leaf(s)) {
        BVHLAB_CHECK_LE(uint64_t(n.child[s]) + n.count[s], uint64_t(tree.refs.size()));
        BVHLAB_CHECK_EQ(n.child[s] % tree.pack, 0u);
      } else {
        BVHLAB_CHECK_LT(uint64_t(i), uint64_t(n.child[s]));
        BVHLAB_CHECK_LT(uint64_t(n.child[s]), uint64_t(tree.nodes.size()));
        depth[n.child[s]] = depth[i] + 1;
      }
    }
  }
  if (tree.quantized()) {
    BVHLAB_CHECK_EQ(tree.qnodes.size(), tree.nodes.size());
    BVHLAB_CHECK_EQ(tree.pack, 4u);
    view_.qnodes = tree.qnodes.data();
  }
  view_.nodes = tree.nodes.data();
  view_.node_count = tree.nodes.size();
  view_.tris = tris_.empty() ? nullptr : tris_.data();
  view_.packs = packs_.empty() ? nullptr : packs_.data();
  view_.ids = tree.refs.data();
  view_.stack_size = (W - 1) * (max_depth + 1) + 1;
  const size_t bytes = wide_inner_bytes(tree) + packs_.size() * sizeof(TrianglePack4);
  view_.prefetch = bytes > kPrefetchTreeBytes;
}

template <int W>
void WideTraverser<W>::trace(std::span<const Ray> rays, Query q, std::span<Hit> hits) const {
  BVHLAB_CHECK_EQ(rays.size(), hits.size());
  fn_(view_, rays.data(), rays.size(), q, hits.data(), nullptr);
}

template <int W>
void WideTraverser<W>::trace_parallel(std::span<const Ray> rays, Query q, std::span<Hit> hits, Executor& exec) const {
  BVHLAB_CHECK_EQ(rays.size(), hits.size());
  exec.run([&] {
    par::for_range<size_t>(0, rays.size(), par::kGrainRays, [&](const par::Range<size_t>& br) {
      fn_(view_, rays.data() + br.begin(), br.size(), q, hits.data() + br.begin(), nullptr);
    });
  });
}

template <int W>
void WideTraverser<W>::trace_counted(std::span<const Ray> rays, Query q, std::span<Hit> hits,
                                     std::span<RayCounters> counters, Executor& exec) const {
  BVHLAB_CHECK_EQ(rays.size(), hits.size());
  BVHLAB_CHECK_EQ(rays.size(), counters.size());
  exec.run([&] {
    par::for_range<size_t>(0, rays.size(), par::kGrainRays, [&](const par::Range<size_t>& br) {
      fn_(view_, rays.data() + br.begin(), br.size(), q, hits.data() + br.begin(), counters.data() + br.begin());
    });
  });
}

template <int W>
Hit WideTraverser<W>::closest_hit(const Ray& ray) const {
  Hit h;
  fn_(view_, &ray, 1, Query::ClosestHit, &h, nullptr);
  return h;
}

template <int W>
Hit WideTraverser<W>::any_hit(const Ray& ray) const {
  Hit h;
  fn_(view_, &ray, 1, Query::AnyHit, &h, nullptr);
  return h;
}

template class WideTraverser<4>;
template class WideTraverser<8>;

}  // namespace bvhlab
