// The common tree (docs/tree-format.md): every builder, Embree's included, ends here, so
// every metric and traversal applies to all of them alike.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <new>
#include <string>
#include <utility>
#include <vector>

#include "core/geometry.hpp"

namespace bvhlab {

struct alignas(32) Node {  // 32 bytes: two nodes per 64-byte cache line
  Aabb bounds;             // 24
  uint32_t first = 0;      // inner: left child (right = first + 1); leaf: first reference
  uint32_t count = 0;      // 0 = inner, else number of references

  bool is_leaf() const { return count != 0; }
};
static_assert(sizeof(Node) == 32, "Node must match the 32-byte on-disk layout");
static_assert(offsetof(Node, first) == 24 && offsetof(Node, count) == 28);

// The allocator of a tree's node array: resize() and emplace_back() without a value
// leave the new nodes unwritten instead of filling them. Every builder writes each node
// it adds, most of them from parallel passes, and a fill first was a serial pass over
// tens of MB that also took every first-touch page fault on one thread (15 ms of the
// 2.8M-node conversion of Embree's LOW tree, measured). Node is an implicit-lifetime
// aggregate, so the allocated storage holds its objects. Give a value (Node{},
// resize(n, Node{})) where a node is read before it is written.
template <class T>
struct NoFillAllocator {
  using value_type = T;
  NoFillAllocator() = default;
  template <class U>
  NoFillAllocator(const NoFillAllocator<U>&) noexcept {}
  T* allocate(size_t n) { return std::allocator<T>().allocate(n); }
  void deallocate(T* p, size_t n) noexcept { std::allocator<T>().deallocate(p, n); }
  template <class U>
  void construct(U*) noexcept {}
  template <class U, class... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }
  friend bool operator==(const NoFillAllocator&, const NoFillAllocator&) { return true; }
};
using NodeArray = std::vector<Node, NoFillAllocator<Node>>;

struct Tree {
  NodeArray nodes;
  std::vector<uint32_t> refs;    // triangle indices into the scene
  bool spatial_splits = false;   // flag bit 0: a triangle may be referenced more than once
};

// What a tree occupies: nodes x 32 + references x 4, the tree file's payload.
inline size_t tree_memory_bytes(const Tree& t) { return t.nodes.size() * sizeof(Node) + t.refs.size() * sizeof(uint32_t); }

struct Scene;

// Every violated invariant of docs/tree-format.md, one readable line each; empty = valid.
// `max_leaf_size` 0 skips the leaf-size bound (e.g. for a tree read from a file whose
// builder is unknown). Stops listing after `max_reports` lines per kind.
std::vector<std::string> check_tree(const Tree& tree, const Scene& scene, uint32_t max_leaf_size = 0,
                                    size_t max_reports = 20);

}  // namespace bvhlab
