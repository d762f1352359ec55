// LBVH (builders/lbvh.cpp; Lauterbach et al. 2009, Karras 2012): Morton codes, a radix
// tree and an SAH leaf collapse; the fastest builder.
#pragma once

#include "builders/builder.hpp"
#include "builders/detail/morton.hpp"

namespace bvhlab {

struct LbvhConfig {
  // 30 by default. Measured on cgal:refined_elephant@subdiv=2 (1.4M triangles), 63
  // bits lowered the SAH by 0.05% (40.47 vs 40.49) and by nothing measurable on the
  // other meshes and on sponza, for ~20% more build time (6 sort passes instead of 3).
  // 63 bits is for scenes whose detail spans more than ~1000x in scale (a small
  // object in a huge box), where 1024 cells per axis put whole objects in one cell
  // and the tree can only split those runs at the middle.
  detail::MortonBits bits = detail::MortonBits::k30;
  bool collapse_sah = true;  // collapse=none keeps leaves of min_leaf_size triangles
  // Karras & Aila 2013's triangle splitting (detail/triangle_split.hpp): at most this
  // fraction of extra references, 0 for none. Their default is 0.3. Needs in.scene.
  float split = 0.f;
  CommonConfig common;
};

Tree build_lbvh(const BuildInput& in, const LbvhConfig& cfg, Executor& exec);

}  // namespace bvhlab
