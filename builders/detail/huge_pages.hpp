// Large arrays backed by 2 MiB pages (Linux transparent huge pages, `madvise` mode).
//
// Why: a builder touches tens of MB of fresh memory (60 MB of nodes for 1.4M
// triangles). On the project's VMs every 4 KiB first-touch page fault costs ~20 us,
// so filling a fresh 60 MB node vector took 250 ms, more than the rest of an LBVH
// build; with MADV_HUGEPAGE before the first touch it takes ~10 ms. (Embree's own
// allocator does the same.) The advice is a hint: where the kernel has no huge pages
// or does not support it, nothing changes but the speed.
#pragma once

#include <cstddef>
#include <cstdint>
#include <algorithm>
#include <cstdlib>
#include <memory>
#include <new>
#include <type_traits>
#include <string>
#include <vector>

#include "core/error.hpp"

namespace bvhlab::detail {

inline constexpr size_t kHugePage = size_t(1) << 21;
// Below this the saving is a few faults; not worth rounding the allocation up.
inline constexpr size_t kHugeMinBytes = 2 * kHugePage;

// Advises huge pages for the 2 MiB-aligned part of [data, data + bytes).
void advise_huge_pages(const void* data, size_t bytes);

// v.reserve(n), placing a fresh allocation on huge pages before anything touches it.
template <class T, class A>
void reserve_huge(std::vector<T, A>& v, size_t n) {
  if (v.capacity() >= n) return;
  std::vector<T, A>().swap(v);
  v.reserve(n);
  advise_huge_pages(v.data(), n * sizeof(T));
}

struct FreeDeleter {
  void operator()(void* p) const { std::free(p); }
};

// An uninitialized array of n trivially constructible T, on huge pages when large.
// Uninitialized on purpose: the parallel passes that fill it also take its page
// faults, spread over the threads, instead of one thread zero-filling it first.
template <class T>
using HugeBuffer = std::unique_ptr<T[], FreeDeleter>;

template <class T>
HugeBuffer<T> huge_buffer(size_t n) {
  static_assert(std::is_trivially_default_constructible_v<T> && std::is_trivially_destructible_v<T>);
  const size_t bytes = std::max<size_t>(n * sizeof(T), 1);
  void* p = nullptr;
  if (bytes >= kHugeMinBytes) {
    p = std::aligned_alloc(kHugePage, (bytes + kHugePage - 1) / kHugePage * kHugePage);
    if (p) advise_huge_pages(p, bytes);
  } else {
    // aligned_alloc wants the size to be a multiple of the alignment.
    constexpr size_t align = std::max(alignof(T), alignof(std::max_align_t));
    p = std::aligned_alloc(align, (bytes + align - 1) / align * align);
  }
  if (!p) throw OutOfMemory("could not allocate " + std::to_string((bytes + (1 << 20) - 1) >> 20) + " MiB");
  return HugeBuffer<T>(static_cast<T*>(p));
}

}  // namespace bvhlab::detail
