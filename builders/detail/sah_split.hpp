// Leaf-versus-split evaluation shared by the SAH builders (sweep_sah, binned_sah) and
// by anything that collapses or restructures subtrees by the same rule.
//
// Cost model (Goldsmith & Salmon 1987; MacDonald & Booth 1990), in the units of
// metrics/sah.hpp before root normalization, so that a builder minimising it node by
// node minimises the number the metric reports:
//   leaf:  ci * n * SA(node)
//   split: ct * SA(node) + ci * (SA(L) * nL + SA(R) * nR)
// Areas are full surface areas in double (Aabb::area), as in the metric.
#pragma once

#include <cstdint>

#include "builders/builder.hpp"
#include "core/geometry.hpp"

namespace bvhlab::detail {

inline double sah_leaf_cost(const CommonConfig& c, double area, uint32_t count) {
  return double(c.ci) * area * double(count);
}

inline double sah_split_cost(const CommonConfig& c, double area, double area_left, uint32_t count_left,
                             double area_right, uint32_t count_right) {
  return double(c.ct) * area + double(c.ci) * (area_left * double(count_left) + area_right * double(count_right));
}

// What to do with a node of `count` primitives once the best split is known:
//  - count <= min_leaf_size: leaf (the parameter's contract: never split below it);
//  - count >  max_leaf_size: split, whatever the SAH says (the leaf would be too big);
//  - otherwise leaf iff it is no more expensive than the best split; an exact tie
//    makes a leaf, since it saves a node for the same cost.
// `have_split` false means no split separates the primitives by the heuristic's own
// criterion; the caller then falls back to an object-middle split when count is too
// big for a leaf, which this function signals by returning false.
inline bool sah_make_leaf(const CommonConfig& c, uint32_t count, bool have_split, double leaf_cost,
                          double best_split_cost) {
  if (count <= c.min_leaf_size) return true;
  if (count > c.max_leaf_size) return false;
  return !have_split || leaf_cost <= best_split_cost;
}

// The bottom-up collapse of a finished tree (treelet, reinsert) by the same rule: an
// inner node of `count` references whose children's subtrees cost `children` (each
// already collapsed) becomes one leaf when sah_make_leaf says so.
inline bool sah_collapses(const CommonConfig& c, double area, uint32_t count, double children) {
  return sah_make_leaf(c, count, true, sah_leaf_cost(c, area, count), double(c.ct) * area + children);
}

// That node's subtree cost after the decision.
inline double sah_collapsed_cost(const CommonConfig& c, double area, uint32_t count, double children) {
  const double leaf = sah_leaf_cost(c, area, count);
  const double inner = double(c.ct) * area + children;
  return sah_make_leaf(c, count, true, leaf, inner) ? leaf : inner;
}

}  // namespace bvhlab::detail
