// The scratch arrays of the bottom-up builders (lbvh, ploc): Buffer, an uninitialized
// array on huge pages when large (detail/huge_pages.hpp), and PodBox, a box that can
// live in one unfilled.
#pragma once

#include <type_traits>

#include "builders/detail/huge_pages.hpp"
#include "core/geometry.hpp"

namespace bvhlab::detail {

// Scratch arrays without a fill, on huge pages when large: each is written in full by
// a parallel pass before it is read, and that pass also takes its page faults, spread
// over the threads (page faults on fresh memory were most of an LBVH build before).
template <class T>
using Buffer = HugeBuffer<T>;

// An Aabb with no default member initializers, so that a Buffer of it stays unfilled.
struct PodBox {
  float lo[3], hi[3];
  static PodBox of(const Aabb& b) { return {{b.min.x, b.min.y, b.min.z}, {b.max.x, b.max.y, b.max.z}}; }
  Aabb aabb() const { return {{lo[0], lo[1], lo[2]}, {hi[0], hi[1], hi[2]}}; }
};
static_assert(std::is_trivially_default_constructible_v<PodBox>);

}  // namespace bvhlab::detail
