// The wide-tree traversal loop (traversal/traverse_wide.hpp), shared by every kernel;
// only the test of one ray against a node's W child boxes differs between them.
//
// Include this after the ISA's `#pragma GCC target` and instantiate it with a BoxTest
// type of the including file's anonymous namespace: the instantiations then have
// internal linkage, so the linker can never hand an AVX2 copy of the loop to a CPU
// without AVX2. It calls no library templates for the same reason; the triangle test
// (traversal/intersect.hpp) and the lane vocabulary (core/simd.hpp) are included before
// the pragma, so their out-of-line copies, where one is made, are the portable ones.
//
// BoxTest::test(node, ray, cull, tnear) returns the bit mask of the children whose box
// the ray enters within [tmin, cull] and writes their entry distances to tnear[0..W),
// with the arithmetic of intersect_box (traversal/detail/wide_lanes.hpp). Where
// BoxTest::kPacks, BoxTest::leaf<AnyHit>(pack, count, ray, best) tests a pack of four
// triangles (traversal/detail/tri4_sse.hpp) when the tree has packs.
// No include guard needed: each ISA file includes it once, in its own namespace scope.

namespace {

struct WideStackEntry {
  uint32_t child;  // node index, or first triangle of a leaf
  uint32_t count;  // 0: a node; else a leaf of that many triangles
  float tnear;
};

// The triangles of one leaf into best; true when an any-hit query may stop. `count`
// is the leaf's slots; a quantized node knows only its packs, so there the padding at
// the leaf's end (kEmptySlot) is left out here (leaf_triangles).
template <class BoxTest, int W>
inline uint32_t leaf_triangles(const bvhlab::WideView<W>& v, uint32_t first, uint32_t count) {
  if constexpr (BoxTest::kQuant) {
    while (count > 0 && v.ids[first + count - 1] == bvhlab::kEmptySlot) --count;
  }
  return count;
}

template <class BoxTest, int W, bool AnyHit>
inline bool test_leaf(const bvhlab::WideView<W>& v, const BoxTest& box, const bvhlab::RayPrecomp& rp, uint32_t first,
                      uint32_t count, bvhlab::Hit& best) {
  using namespace bvhlab;
  if (BoxTest::kPacks && v.packs) {
    // Four at a time from the leaf's packs (its first slot is a multiple of 4). On a
    // quantized tree the last pack's own ids say how many of its lanes are triangles,
    // which keeps the refs array out of the cache.
    const TrianglePack4* p = v.packs + first / 4;
    for (uint32_t left = count; left > 0; left -= left < 4 ? left : 4, ++p) {
      uint32_t n = left < 4 ? left : 4;
      if (BoxTest::kQuant && left == 4)
        n -= uint32_t(p->id[3] == kEmptySlot) + uint32_t(p->id[2] == kEmptySlot) + uint32_t(p->id[1] == kEmptySlot);
      if (box.template leaf<AnyHit>(*p, n, rp, best)) return true;
    }
    return false;
  }
  count = leaf_triangles<BoxTest, W>(v, first, count);
  if (BoxTest::kPacks && v.scene_tris) {
    // Index leaves: packs gathered from the scene's triangles.
    for (uint32_t at = first, left = count; left > 0; left -= left < 4 ? left : 4, at += 4) {
      const uint32_t n = left < 4 ? left : 4;
      alignas(32) TrianglePack4 g;
      for (uint32_t lane = 0; lane < 4; ++lane) {
        const uint32_t id = lane < n ? v.ids[at + lane] : v.ids[at];
        const float* f = &v.scene_tris[id].v0.x;
        for (int k = 0; k < 9; ++k) g.v[k][lane] = f[k];
        g.id[lane] = id;
      }
      if (box.template leaf<AnyHit>(g, n, rp, best)) return true;
    }
    return false;
  }
  for (uint32_t k = first; k < first + count; ++k) {
    const Triangle& tri = v.scene_tris ? v.scene_tris[v.ids[k]] : v.tris[k];
    float t, u, w;
    if (intersect_triangle(rp, tri, best.t, t, u, w) && closer(t, v.ids[k], best)) {
      best = Hit{v.ids[k], t, u, w};
      if constexpr (AnyHit) return true;
    }
  }
  return false;
}

template <int W, class BoxTest, bool Count, bool AnyHit>
inline bvhlab::Hit wide_trace_one(const bvhlab::WideView<W>& v, const BoxTest& box, const bvhlab::Ray& ray,
                                  bvhlab::RayCounters* c, WideStackEntry* stack) {
  using namespace bvhlab;
  Hit best;
  if (v.node_count == 0) return best;
  RayPrecomp rp(ray, RayPrecomp::kBoxOnly);
  bool sheared = false;  // the triangle part of rp, made at the first leaf (intersect.hpp)
  const auto need_shear = [&] {
    if (!sheared) {
      rp.shear(ray);
      sheared = true;
    }
  };
  const typename BoxTest::RayState rs(rp);
  // Counting on a quantized tree also tests the exact boxes (grid_only_entries).
  const typename ExactBoxTest<W>::RayState rs1(rp);
  best.t = ray.tmax;  // doubles as the culling distance; a miss ends with t = +inf
  uint32_t sp = 0;
  uint32_t cur_child = 0, cur_count = 0;  // the root node
  for (;;) {
    if (cur_count != 0) {
      if constexpr (Count) {
        c->tri_tests += leaf_triangles<BoxTest, W>(v, cur_child, cur_count);
        ++c->leaf_visits;
      }
      need_shear();
      if (test_leaf<BoxTest, W, AnyHit>(v, box, rp, cur_child, cur_count, best)) return best;
    } else {
      const typename BoxTest::Node& n = BoxTest::node(v, cur_child);
      alignas(64) float tn[W];
      uint32_t mask = box.test(n, rs, best.t * kCullSlack, tn);
      if constexpr (Count) {
        ++c->node_visits;
        c->node_tests += uint32_t(__builtin_popcount(BoxTest::used(n)));
        if constexpr (BoxTest::kQuant) {
          // The children the exact boxes would not have let in.
          alignas(64) float exact_tn[W];
          const uint32_t exact = ExactBoxTest<W>().test(v.nodes[cur_child], rs1, best.t * kCullSlack, exact_tn);
          c->grid_only_entries += uint32_t(__builtin_popcount(mask & ~exact));
        }
      }
      if constexpr (AnyHit) {
        // Any hit: the leaves among the hit children first, as they can end the query
        // without another node load.
        const uint32_t leaves = BoxTest::leaves(n);
        for (uint32_t m = mask & leaves; m; m &= m - 1) {
          const int s = __builtin_ctz(m);
          const uint32_t first = BoxTest::child(n, s), cnt = BoxTest::count(n, s);
          if constexpr (Count) {
            c->tri_tests += leaf_triangles<BoxTest, W>(v, first, cnt);
            ++c->leaf_visits;
          }
          need_shear();
          if (test_leaf<BoxTest, W, AnyHit>(v, box, rp, first, cnt, best)) return best;
        }
        mask &= ~leaves;
      }
      if (mask != 0) {
        // The hit children, nearest first (equal distances keep slot order); an any-hit
        // query takes them in slot order, as any occluder ends it (4 % faster on
        // sponza's shadow rays, and the answer is the same).
        uint32_t order[W];
        int k = 0;
        while (mask) {
          const int s = __builtin_ctz(mask);
          mask &= mask - 1;
          int j = k++;
          while (!AnyHit && j > 0 && tn[order[j - 1]] > tn[s]) {
            order[j] = order[j - 1];
            --j;
          }
          order[j] = uint32_t(s);
        }
        for (int j = k - 1; j > 0; --j) {
          const int s = int(order[j]);
          const uint32_t ch = BoxTest::child(n, s), cnt = BoxTest::count(n, s);
          // Deferred children are most often visited later: on a tree beyond the last
          // cache level, start their loads now (WideView::prefetch).
          if (v.prefetch) {
            if (cnt == 0) {
              const char* pn = reinterpret_cast<const char*>(&BoxTest::node(v, ch));
              for (int line = 0; line < int(sizeof(typename BoxTest::Node)); line += 64) __builtin_prefetch(pn + line);
            } else if (v.packs) {
              __builtin_prefetch(v.packs + ch / 4);
            }
          }
          stack[sp++] = {ch, cnt, tn[s]};
        }
        cur_child = BoxTest::child(n, int(order[0]));
        cur_count = BoxTest::count(n, int(order[0]));
        continue;
      }
    }
    // The next deferred child that can still hold a closer (or equally close,
    // smaller-index) hit; the slack keeps equal-t ties tree-independent (intersect.hpp).
    for (;;) {
      if (sp == 0) {
        if (!best.hit()) best.t = __builtin_inff();
        return best;
      }
      --sp;
      if (stack[sp].tnear <= best.t * kCullSlack) break;
    }
    cur_child = stack[sp].child;
    cur_count = stack[sp].count;
  }
}

// The batch entry every kernel exports: rays[0..n) with one stack for the batch.
template <int W, class BoxTest>
inline void wide_trace_batch(const bvhlab::WideView<W>& v, const bvhlab::Ray* rays, size_t n, bvhlab::Query q,
                             bvhlab::Hit* hits, bvhlab::RayCounters* counters) {
  using namespace bvhlab;
  const BoxTest box;
  constexpr uint32_t kInline = 512;
  WideStackEntry inline_stack[kInline];
  WideStackEntry* stack = inline_stack;
  WideStackEntry* heap = nullptr;
  if (v.stack_size > kInline) stack = heap = new WideStackEntry[v.stack_size];
  const bool any = q == Query::AnyHit;
  for (size_t i = 0; i < n; ++i) {
    if (counters) {
      counters[i] = {};
      hits[i] = any ? wide_trace_one<W, BoxTest, true, true>(v, box, rays[i], &counters[i], stack)
                    : wide_trace_one<W, BoxTest, true, false>(v, box, rays[i], &counters[i], stack);
    } else {
      hits[i] = any ? wide_trace_one<W, BoxTest, false, true>(v, box, rays[i], nullptr, stack)
                    : wide_trace_one<W, BoxTest, false, false>(v, box, rays[i], nullptr, stack);
    }
  }
  delete[] heap;
}

}  // namespace
