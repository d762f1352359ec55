// The parallel patterns every builder and metric uses, with the determinism rule of
// core/executor.hpp built in, and the grain sizes named once.
//
//  - for_range: elementwise work over [begin, end); TBB may split it any way, so only
//    for bodies where each element's result depends on that element alone.
//  - for_chunks: work over fixed chunks of `chunk` elements, chunk c being
//    [c * chunk, min(n, (c + 1) * chunk)); a body may keep per-chunk state (partial
//    bins, counts) indexed by c, since the chunks are the same for any thread count.
//  - reduce_chunks: a reduction that maps each fixed chunk to a value in parallel and
//    combines the values in chunk order, left to right: the same result at any thread
//    count, floating point and the sign of a zero in a min or max included.
//  - invoke: two or three independent calls at once.
// Everything runs in the calling thread's task arena, which is the Executor's.
#pragma once

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>
#include <tbb/partitioner.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace bvhlab::par {

// Elements (primitives, nodes, codes) per task of an elementwise pass: big enough that
// the task costs nothing against the work, small enough for 2..64 threads to share.
inline constexpr size_t kGrainElements = size_t(1) << 14;
// Elements per task where each costs more (a node's refit, a triangle's split search).
inline constexpr size_t kGrainHeavy = 1024;
// Rays per task of a traversal: a ray costs microseconds.
inline constexpr size_t kGrainRays = 256;
// One task per item (items that are whole subtrees or treelets).
inline constexpr size_t kGrainOne = 1;
// Primitives below which a subtree is built by the task that reached it.
inline constexpr uint32_t kSubtreeGrain = 4096;

template <class T>
using Range = tbb::blocked_range<T>;

template <class T, class F>
void for_range(T begin, T end, size_t grain, F&& f) {
  tbb::parallel_for(Range<T>(begin, end, grain), std::forward<F>(f));
}

// f(i) for every i in [0, n): items that are each a task's worth (chunks, subtrees).
template <class T, class F>
void for_each_index(T n, F&& f) {
  tbb::parallel_for(T(0), n, std::forward<F>(f));
}

// f(c, begin, end) for every fixed chunk c of [0, n).
template <class T, class F>
void for_chunks(T n, T chunk, F&& f) {
  const T chunks = (n + chunk - 1) / chunk;
  tbb::parallel_for(
      Range<T>(0, chunks, 1),
      [&](const Range<T>& r) {
        for (T c = r.begin(); c != r.end(); ++c) f(c, c * chunk, std::min(n, (c + 1) * chunk));
      },
      tbb::simple_partitioner());
}

// map(begin, end) of every fixed chunk, combined in chunk order: combine(combine(
// identity, m0), m1) ...
template <class T, class V, class Map, class Combine>
V reduce_chunks(T n, T chunk, V identity, Map&& map, Combine&& combine) {
  const T chunks = (n + chunk - 1) / chunk;
  std::vector<V> part(chunks, identity);
  for_chunks(n, chunk, [&](T c, T b, T e) { part[c] = map(b, e); });
  V acc = identity;
  for (const V& v : part) acc = combine(acc, v);
  return acc;
}

template <class... F>
void invoke(F&&... f) {
  tbb::parallel_invoke(std::forward<F>(f)...);
}

}  // namespace bvhlab::par
