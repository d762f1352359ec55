// SBVH: binned SAH with spatial splits.
//
// Method (Stich, Friedrich & Dietrich 2009, "Spatial splits in bounding volume
// hierarchies", HPG): top-down, and at each node the better by SAH (MacDonald & Booth
// 1990) of
//  - an object split: centroids binned as binned_sah does (Wald 2007), the same bins,
//    the same small-node rule, the same partition arithmetic (detail/binning.hpp);
//  - a spatial split: `spatial_bins` equal slabs per axis of the node's box, every
//    reference "chopped" into the slabs it spans (the box of the triangle's part in
//    each slab, from its corners and edge crossings: chop()), counted where it enters
//    and where it leaves (section 4.2). A split at a plane duplicates the references
//    that straddle it, cut by the clip of core/clip.hpp.
// Nodes of at most 12 references take binned_sah's exact object split instead of bins
// (detail/exact_split.hpp); nodes of 65,536 or more bin in parallel over fixed chunks.
// Spatial splits are searched only where the object split's two children overlap by
// more than alpha * SA(root) (section 4.3, their lambda): elsewhere they cannot gain
// much, and the search is most of the build time. After choosing a spatial split each
// straddling reference is "unsplit" to one side when that is cheaper than duplicating
// it, greedily in reference order (section 4.4).
//
// A fragment's box is the float box of the triangle clipped at the plane, rounded
// outward, intersected with the reference's current box, with the plane as the shared
// face: the leaves' boxes together cover each triangle (docs/tree-format.md,
// invariant 2 with flag bit 0), and no child box exceeds its parent's.
//
// Memory is bounded by `budget`: the reference array holds budget * n records and each
// node owns a range [begin, cap) of it, its references first and spare room after.
// Splits share the spare room between the children in proportion to their counts; a
// spatial split that needs more than the node's room is not taken, so where the room is
// spent the node falls back to object splits. Every size and every split is a function
// of counts and coordinates alone, never of the thread count or of task order, so the
// tree bytes are the same at any thread count. Subtrees run as tasks
// (detail/top_down.hpp); leaves are then packed in node order.
//
// A triangle never appears twice in one leaf: the fragments of a split go to different
// children, and each node's references come from distinct triangles (by induction from
// the root's one reference per triangle).
//
// When to choose it: scenes of large, long or diagonal triangles (architecture, CAD),
// where it gives the lowest SAH of our builders (docs/builders.md has the numbers);
// on finely tessellated closed meshes it gives binned_sah's tree at a little more cost.
#include "builders/sbvh.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "builders/detail/binning.hpp"
#include "builders/detail/exact_split.hpp"
#include "builders/detail/huge_pages.hpp"
#include "builders/detail/sah_split.hpp"
#include "builders/detail/top_down.hpp"
#include "core/clip.hpp"
#include "core/error.hpp"
#include "core/parallel.hpp"

namespace bvhlab {
namespace {

using namespace detail;  // boxes and bins (detail/binning.hpp), the top-down recursion

constexpr uint32_t kMaxBins = kMaxSbvhBins;
static_assert(kMaxBins <= kMaxBinCount);
// Bins per node (bins_for), the parallel binning's kParallelBinMin and kBinChunk: those
// of binned_sah (detail/binning.hpp), for object and spatial bins alike.

struct SbvhItem {
  uint32_t begin = 0, end = 0;
  uint32_t cap = 0;  // [end, cap) is this node's spare room for duplicated references
  Aabb bounds;       // of its references' boxes
  Aabb cbounds;      // of their centroids (centroid4)
};

// The planes of `nb` equal slabs of [lo, hi] on one axis, as floats: pos[0] = lo,
// pos[nb] = hi, non-decreasing. A reference enters at the slab holding its low end
// and leaves at the one holding its high end; both are found by comparing with these
// same floats, so binning, the split and the clip agree on which side a box lies.
struct Slabs {
  float pos[kMaxBins + 1];
  uint32_t nb = 0;
  double lo = 0.0, scale = 0.0;

  Slabs(float l, float h, uint32_t bins) : nb(bins), lo(l) {
    const double ext = double(h) - double(l);
    scale = double(bins) / ext;
    pos[0] = l;
    for (uint32_t j = 1; j < bins; ++j) pos[j] = std::clamp(float(double(l) + ext * j / bins), l, h);
    pos[bins] = h;
    for (uint32_t j = 1; j <= bins; ++j) pos[j] = std::max(pos[j], pos[j - 1]);
  }
  uint32_t guess(float x) const {
    const double g = (double(x) - lo) * scale;
    return g <= 0.0 ? 0u : (g >= double(nb - 1) ? nb - 1 : uint32_t(g));
  }
  // The last slab j with pos[j] <= x.
  uint32_t enter(float x) const {
    uint32_t k = guess(x);
    while (k > 0 && pos[k] > x) --k;
    while (k + 1 < nb && pos[k + 1] <= x) ++k;
    return k;
  }
  // The first slab j with x <= pos[j + 1].
  uint32_t leave(float x) const {
    uint32_t k = guess(x);
    while (k > 0 && pos[k] >= x) --k;
    while (k + 1 < nb && pos[k + 1] < x) ++k;
    return k;
  }
  // Slabs [first, last] of a reference; a flat box exactly on a plane is in one slab.
  void span(const PrimRef& r, int axis, uint32_t& first, uint32_t& last) const {
    first = enter(r.lo[axis]);
    last = std::max(first, leave(r.hi[axis]));
  }
};

// The box of `piece` rounded outward, inside the reference's box and within
// [lo_a, hi_a] on the clip axis. False when that is empty: the reference's triangle has
// nothing there (its box can be larger than its fragment).
bool piece_box(const ClipPolygon& piece, const PrimRef& r, int axis, float lo_a, float hi_a, PrimRef& out) {
  double plo[3], phi[3];
  polygon_bounds(piece, plo, phi);
  out = r;
  for (int a = 0; a < 3; ++a) {
    out.lo[a] = std::max(piece.n > 0 ? round_down(plo[a]) : r.hi[a], r.lo[a]);
    out.hi[a] = std::min(piece.n > 0 ? round_up(phi[a]) : r.lo[a], r.hi[a]);
  }
  out.lo[axis] = std::max(out.lo[axis], lo_a);
  out.hi[axis] = std::min(out.hi[axis], hi_a);
  return piece.n > 0 && out.lo[0] <= out.hi[0] && out.lo[1] <= out.hi[1] && out.lo[2] <= out.hi[2];
}

struct SpatialSplit {
  double cost = std::numeric_limits<double>::infinity();
  int axis = -1;
  uint32_t plane = 0;  // index into the axis's Slabs
  float pos = 0.f;
  Box4 lbox = Box4::empty(), rbox = Box4::empty();
  uint32_t nl = 0, nr = 0;
};

struct SpatialBins {
  Box4 box[kMaxBins];
  uint32_t enter[kMaxBins], leave[kMaxBins];

  void clear(uint32_t nb) {
    for (uint32_t b = 0; b < nb; ++b) {
      box[b] = Box4::empty();
      enter[b] = leave[b] = 0;
    }
  }
  void merge(const SpatialBins& o, uint32_t nb) {
    for (uint32_t b = 0; b < nb; ++b) {
      box[b].extend(o.box[b]);
      enter[b] += o.enter[b];
      leave[b] += o.leave[b];
    }
  }
};

class SbvhSplitter {
 public:
  using Item = SbvhItem;

  SbvhSplitter(PrimRef* refs, const Scene& scene, const BuildInput& in, const SbvhConfig& cfg, double min_overlap)
      : refs_(refs), scene_(scene), in_(in), cfg_(cfg), common_(cfg.common), min_overlap_(min_overlap) {}

  bool split(const Item& node, Item& left, Item& right) const {
    const uint32_t n = node.end - node.begin;
    if (n <= 1 || n <= common_.min_leaf_size) return false;
    const double area = node.bounds.area();
    if (n <= kExactMax) return split_small(node, area, left, right);
    const BinMap map(node.cbounds, bins_for(cfg_.bins, n));
    ObjectSplit os;
    if (map.any_axis()) os = find_object_split(node, map, area);
    SpatialSplit ss;
    if (node.cap > node.end) {
      const bool overlapping =
          os.axis < 0 || overlap_area(os.lbox, os.rbox) > min_overlap_;
      if (overlapping) ss = find_spatial_split(node, area);
    }
    const bool have = os.axis >= 0 || ss.axis >= 0;
    const double best = std::min(os.cost, ss.cost);
    if (detail::sah_make_leaf(common_, n, have, detail::sah_leaf_cost(common_, area, n), best)) return false;
    if (ss.axis >= 0 && ss.cost < os.cost && split_spatial(node, ss, left, right)) return true;
    if (os.axis >= 0) {
      split_object(node, map, os, left, right);
      return true;
    }
    split_middle(node, left, right);
    return true;
  }

 private:
  // A node of at most kExactMax references: binned_sah's exact object split
  // (detail/exact_split.hpp) against the spatial one.
  bool split_small(const Item& node, double area, Item& left, Item& right) const {
    const uint32_t n = node.end - node.begin;
    PrimRef* p = refs_ + node.begin;
    ExactSplit es;
    find_exact_split(p, n, area, common_, es);
    SpatialSplit ss;
    if (node.cap > node.end) {
      Box4 lbox = Box4::empty(), rbox = Box4::empty();
      for (uint32_t k = 0; k < n; ++k) (k < es.k ? lbox : rbox).extend(es.box[es.order[es.axis][k]]);
      if (overlap_area(lbox, rbox) > min_overlap_) ss = find_spatial_split(node, area);
    }
    const double best = std::min(es.cost, ss.cost);
    if (detail::sah_make_leaf(common_, n, true, detail::sah_leaf_cost(common_, area, n), best)) return false;
    if (ss.axis >= 0 && ss.cost < es.cost && split_spatial(node, ss, left, right)) return true;
    PrimRef tmp[kExactMax];
    Box4 lb, rb, lc, rc;
    apply_exact_split(p, n, es, tmp, lb, rb, lc, rc);
    const uint32_t nl = es.k, nr = n - es.k;
    place(node, nl, nr, left, right);
    if (right.begin != node.begin + nl)
      std::memmove(refs_ + right.begin, refs_ + node.begin + nl, size_t(nr) * sizeof(PrimRef));
    left.bounds = lb.aabb();
    right.bounds = rb.aabb();
    left.cbounds = lc.aabb();
    right.cbounds = rc.aabb();
    return true;
  }

  static double overlap_area(const Box4& a, const Box4& b) {
    const Box4 o{L4::max(a.lo, b.lo), L4::min(a.hi, b.hi)};
    float l[4], h[4];
    L4::storeu(l, o.lo);
    L4::storeu(h, o.hi);
    if (!(l[0] <= h[0] && l[1] <= h[1] && l[2] <= h[2])) return 0.0;
    return area_of(o);
  }

  ObjectSplit find_object_split(const Item& node, const BinMap& map, double area) const {
    const uint32_t nb = map.last + 1;
    BinSet bins;  // not initialised: cleared for the `nb` bins used
    bins.clear(nb);
    const uint32_t n = node.end - node.begin;
    if (n < kParallelBinMin) {
      bins.add(refs_, node.begin, node.end, map);
    } else {
      std::unique_ptr<BinSet[]> part(new BinSet[bin_chunks(n)]);  // default-init: no zero fill
      par::for_chunks<uint32_t>(n, kBinChunk, [&](uint32_t c, uint32_t b, uint32_t e) {
        part[c].clear(nb);
        part[c].add(refs_, node.begin + b, node.begin + e, map);
      });
      for (uint32_t c = 0; c < bin_chunks(n); ++c) bins.merge(part[c], nb);
    }
    return best_object_split(bins, map, nb, area, common_);
  }

  const Triangle& triangle(const PrimRef& r) const { return scene_.triangles[in_.ids[r.id]]; }

  // Chopped binning of one reference over slabs [first, last] of `s`, in one sweep over
  // the slabs. A triangle's part in a slab is convex and its corners are the triangle's
  // corners in the slab and the crossings of its edges with the slab's two planes, so
  // the part's box is the box of those points: each plane's crossings are computed once,
  // for the slabs on both sides of it, and no polygon is built (clipping the remaining
  // polygon at every plane, then taking the piece's bounds, was half the build). The
  // first and last slab take all of the triangle below and above their inner plane, as
  // a clip would; the box is then cut to the slab and to the reference's box. A corner on
  // a plane is in both slabs, an edge ending on a plane crosses nothing (core/clip.hpp's
  // rule). These boxes only estimate the children for the cost: they are in float,
  // rounded to nearest, 4 wide; the boxes a split stores come from split_spatial's clip,
  // rounded outward.
  void chop(const PrimRef& r, int axis, const Slabs& s, uint32_t first, uint32_t last, SpatialBins& bins) const {
    const Triangle& t = triangle(r);
    const F4 v[3] = {L4::set(t.v0.x, t.v0.y, t.v0.z, 0.f), L4::set(t.v1.x, t.v1.y, t.v1.z, 0.f),
                     L4::set(t.v2.x, t.v2.y, t.v2.z, 0.f)};
    const float x[3] = {t.v0[axis], t.v1[axis], t.v2[axis]};
    // Corners in order along the axis, so each slab takes the next ones.
    int o[3] = {0, 1, 2};
    if (x[o[1]] < x[o[0]]) std::swap(o[0], o[1]);
    if (x[o[2]] < x[o[1]]) std::swap(o[1], o[2]);
    if (x[o[1]] < x[o[0]]) std::swap(o[0], o[1]);
    const F4 rlo = L4::load(r.lo), rhi = L4::load(r.hi);
    // The slab's planes in the axis lane, no bound in the others; built in registers (a
    // scalar store into an array then read 4 wide stalled on store forwarding).
    const L4::I lane = L4::lane_mask(axis);
    const F4 no_lo = L4::splat(-std::numeric_limits<float>::infinity());
    const F4 no_hi = L4::splat(std::numeric_limits<float>::infinity());
    Box4 below = Box4::empty();  // crossings of the slab's lower plane
    int next = 0;                // corners o[0 .. next) lie strictly below the current slab
    for (uint32_t k = first; k <= last; ++k) {
      Box4 piece = below, above = Box4::empty();
      if (k < last) {
        const float pos = s.pos[k + 1];
        for (int e = 0; e < 3; ++e) {
          const int b = e == 2 ? 0 : e + 1;
          // Float differences of floats have the exact sign: the straddle test is exact.
          const float da = x[e] - pos, db = x[b] - pos;
          if ((da < 0.f && db > 0.f) || (da > 0.f && db < 0.f)) {
            const F4 c = v[e] + (v[b] - v[e]) * L4::splat(da / (da - db));
            above.extend(c, c);
          }
        }
        piece.extend(above);
        // Corners up to the upper plane; those on it stay for the next slab too.
        for (int i = next; i < 3 && x[o[i]] <= pos; ++i) piece.extend(v[o[i]], v[o[i]]);
        while (next < 3 && x[o[next]] < pos) ++next;
      } else {
        for (int i = next; i < 3; ++i) piece.extend(v[o[i]], v[o[i]]);
      }
      below = above;
      const Box4 cut{L4::max(L4::max(piece.lo, rlo), L4::select(lane, L4::splat(s.pos[k]), no_lo)),
                     L4::min(L4::min(piece.hi, rhi), L4::select(lane, L4::splat(s.pos[k + 1]), no_hi))};
      if (le3(cut.lo, cut.hi)) bins.box[k].extend(cut);
    }
  }

  // Spatial bins of references [begin, end) on one axis, cleared first.
  void bin_spatial(uint32_t begin, uint32_t end, int a, const Slabs& s, SpatialBins& bins) const {
    bins.clear(s.nb);
    for (uint32_t i = begin; i < end; ++i) {
      const PrimRef& r = refs_[i];
      uint32_t first, last;
      s.span(r, a, first, last);
      ++bins.enter[first];
      ++bins.leave[last];
      if (first == last)
        bins.box[first].extend(Box4::of(r));
      else
        chop(r, a, s, first, last, bins);
    }
  }

  SpatialSplit find_spatial_split(const Item& node, double area) const {
    const uint32_t n = node.end - node.begin;
    const uint32_t nb = bins_for(cfg_.spatial_bins, n);
    const uint64_t room = uint64_t(node.cap) - node.begin;
    SpatialSplit best;
    SpatialBins bins;
    std::unique_ptr<SpatialBins[]> part;  // per chunk, for big nodes
    if (n >= kParallelBinMin) part.reset(new SpatialBins[bin_chunks(n)]);
    double right_area[kMaxBins];
    uint32_t right_count[kMaxBins];
    for (int a = 0; a < 3; ++a) {
      if (!(node.bounds.max[a] > node.bounds.min[a])) continue;
      const Slabs s(node.bounds.min[a], node.bounds.max[a], nb);
      if (n < kParallelBinMin) {
        bin_spatial(node.begin, node.end, a, s, bins);
      } else {
        par::for_chunks<uint32_t>(n, kBinChunk, [&](uint32_t c, uint32_t b, uint32_t e) {
          bin_spatial(node.begin + b, node.begin + e, a, s, part[c]);
        });
        bins.clear(nb);
        for (uint32_t c = 0; c < bin_chunks(n); ++c) bins.merge(part[c], nb);
      }
      Box4 box = Box4::empty();
      uint32_t cnt = 0;
      for (uint32_t b = nb - 1; b >= 1; --b) {
        box.extend(bins.box[b]);
        cnt += bins.leave[b];
        right_area[b] = cnt ? area_of(box) : 0.0;
        right_count[b] = cnt;
      }
      box = Box4::empty();
      cnt = 0;
      for (uint32_t b = 1; b < nb; ++b) {
        box.extend(bins.box[b - 1]);
        cnt += bins.enter[b - 1];
        if (cnt == 0 || right_count[b] == 0) continue;
        if (uint64_t(cnt) + right_count[b] > room) continue;    // no room for the duplicates
        if (cnt == n && right_count[b] == n) continue;          // both sides everything: no progress
        if (!(s.pos[b] > s.pos[0] && s.pos[b] < s.pos[nb])) continue;
        const double cost = detail::sah_split_cost(common_, area, area_of(box), cnt, right_area[b], right_count[b]);
        if (cost < best.cost) {
          best.cost = cost;
          best.axis = a;
          best.plane = b;
          best.pos = s.pos[b];
          best.nl = cnt;
          best.nr = right_count[b];
          best.lbox = box;
          best.rbox = Box4::empty();
          for (uint32_t k = b; k < nb; ++k) best.rbox.extend(bins.box[k]);
        }
      }
    }
    return best;
  }

  // The spare room of a node split into nl and nr references: shared in proportion.
  static void place(const Item& node, uint32_t nl, uint32_t nr, Item& left, Item& right) {
    const uint64_t room = uint64_t(node.cap) - node.begin;
    const uint64_t spare = room - nl - nr;
    const uint32_t lspare = uint32_t(spare * nl / (uint64_t(nl) + nr));
    left.begin = node.begin;
    left.end = node.begin + nl;
    left.cap = left.end + lspare;
    right.begin = left.cap;
    right.end = right.begin + nr;
    right.cap = node.cap;
  }

  bool split_spatial(const Item& node, const SpatialSplit& ss, Item& left, Item& right) const {
    const uint32_t n = node.end - node.begin;
    const int axis = ss.axis;
    const Slabs s(node.bounds.min[axis], node.bounds.max[axis], bins_for(cfg_.spatial_bins, n));
    BVHLAB_CHECK(s.pos[ss.plane] == ss.pos);
    // The sides are built out of place and copied back over the node's range. Nodes up
    // to kScratchMax, nearly all the splits, use buffers kept per thread, so a split
    // allocates nothing; bigger ones take their own (a thread's buffers stay small).
    constexpr uint32_t kScratchMax = 4096;
    static thread_local std::vector<PrimRef> kept_l, kept_r;
    std::vector<PrimRef> own_l, own_r;
    std::vector<PrimRef>& lout = n <= kScratchMax ? kept_l : own_l;
    std::vector<PrimRef>& rout = n <= kScratchMax ? kept_r : own_r;
    lout.clear();
    rout.clear();
    lout.reserve(ss.nl);
    rout.reserve(ss.nr);
    // The children's boxes and centroid boxes as the references go in, in array order
    // (range_bounds's order, so the same zeros' signs).
    Box4 lb = Box4::empty(), lc = Box4::empty(), rb = Box4::empty(), rc = Box4::empty();
    auto to_left = [&](const PrimRef& p) {
      lout.push_back(p);
      const F4 c = centroid4(p);
      lb.extend(Box4::of(p));
      lc.extend(c, c);
    };
    auto to_right = [&](const PrimRef& p) {
      rout.push_back(p);
      const F4 c = centroid4(p);
      rb.extend(Box4::of(p));
      rc.extend(c, c);
    };
    // Unsplitting (section 4.4) against the children as the binning saw them,
    // updated as references are moved whole.
    Box4 b1 = ss.lbox, b2 = ss.rbox;
    uint32_t n1 = ss.nl, n2 = ss.nr;
    for (uint32_t i = node.begin; i < node.end; ++i) {
      const PrimRef& r = refs_[i];
      uint32_t first, last;
      s.span(r, axis, first, last);
      if (last < ss.plane) {
        to_left(r);
        continue;
      }
      if (first >= ss.plane) {
        to_right(r);
        continue;
      }
      ClipPolygon below, above;
      PrimRef lp, rp;
      bool has_l = true, has_r = true;
      if (clip_polygon(ClipPolygon::of(triangle(r)), axis, double(ss.pos), &below, &above)) {
        has_l = piece_box(below, r, axis, r.lo[axis], ss.pos, lp);
        has_r = piece_box(above, r, axis, ss.pos, r.hi[axis], rp);
      } else {  // cannot happen for a triangle, but stay covering: the box halves
        lp = rp = r;
        lp.hi[axis] = ss.pos;
        rp.lo[axis] = ss.pos;
      }
      if (!has_r) {
        to_left(r);
        --n2;
        continue;
      }
      if (!has_l) {
        to_right(r);
        --n1;
        continue;
      }
      const Box4 whole = Box4::of(r);
      const double a1 = area_of(b1), a2 = area_of(b2);
      Box4 u1 = b1, u2 = b2;
      u1.extend(whole);
      u2.extend(whole);
      const double c_split = a1 * n1 + a2 * n2;
      const double c_left = n2 > 1 ? area_of(u1) * n1 + a2 * (n2 - 1) : std::numeric_limits<double>::infinity();
      const double c_right = n1 > 1 ? a1 * (n1 - 1) + area_of(u2) * n2 : std::numeric_limits<double>::infinity();
      if (c_left < c_split && c_left <= c_right) {
        to_left(r);
        b1 = u1;
        --n2;
      } else if (c_right < c_split) {
        to_right(r);
        b2 = u2;
        --n1;
      } else {
        to_left(lp);
        to_right(rp);
      }
    }
    const uint32_t nl = uint32_t(lout.size()), nr = uint32_t(rout.size());
    if (nl == 0 || nr == 0) return false;  // rounding emptied a side: the caller takes an object split
    BVHLAB_CHECK_LE(uint64_t(nl) + nr, uint64_t(node.cap) - node.begin);
    place(node, nl, nr, left, right);
    std::memcpy(refs_ + left.begin, lout.data(), size_t(nl) * sizeof(PrimRef));
    std::memcpy(refs_ + right.begin, rout.data(), size_t(nr) * sizeof(PrimRef));
    left.bounds = lb.aabb();
    left.cbounds = lc.aabb();
    right.bounds = rb.aabb();
    right.cbounds = rc.aabb();
    return true;
  }

  // In place, two-sided, as binned_sah; then the right side moves up past the left
  // child's share of the spare room.
  void split_object(const Item& node, const BinMap& map, const ObjectSplit& os, Item& left, Item& right) const {
    Aabb lcb, rcb;
    const uint32_t l = partition_in_place(refs_, node.begin, node.end, map, os.axis, int32_t(os.bin), lcb, rcb);
    const uint32_t nl = l - node.begin, nr = node.end - l;
    BVHLAB_CHECK_EQ(nl, os.nl);
    place(node, nl, nr, left, right);
    if (right.begin != l) std::memmove(refs_ + right.begin, refs_ + l, size_t(nr) * sizeof(PrimRef));
    left.bounds = os.lbox.aabb();
    right.bounds = os.rbox.aabb();
    left.cbounds = lcb;
    right.cbounds = rcb;
  }

  // Every centroid in one point and no spatial split: halves, for the leaf size.
  void split_middle(const Item& node, Item& left, Item& right) const {
    const uint32_t n = node.end - node.begin, nl = n / 2, nr = n - nl;
    place(node, nl, nr, left, right);
    if (right.begin != node.begin + nl)
      std::memmove(refs_ + right.begin, refs_ + node.begin + nl, size_t(nr) * sizeof(PrimRef));
    range_bounds(refs_, left.begin, left.end, left.bounds, left.cbounds);
    range_bounds(refs_, right.begin, right.end, right.bounds, right.cbounds);
  }

  PrimRef* refs_;
  const Scene& scene_;
  const BuildInput& in_;
  const SbvhConfig& cfg_;
  const CommonConfig& common_;
  double min_overlap_;
};

void build_into(Tree& tree, const BuildInput& in, const SbvhConfig& cfg, uint32_t capacity) {
  const uint32_t n = in.size();
  HugeBuffer<PrimRef> refs = huge_buffer<PrimRef>(capacity);
  for (uint32_t k = 0; k < n; ++k) refs[k] = PrimRef::of(in.bounds[k], k);
  SbvhItem root{0, n, capacity, {}, {}};
  range_bounds(refs.get(), 0, n, root.bounds, root.cbounds);
  const SbvhSplitter s(refs.get(), *in.scene, in, cfg, double(cfg.alpha) * root.bounds.area());
  build_top_down(s, root, tree.nodes);

  // Leaves in node order, packed: the spare room between them goes.
  uint64_t total = 0;
  for (const Node& nd : tree.nodes)
    if (nd.is_leaf()) total += nd.count;
  tree.refs.resize(total);
  uint32_t at = 0;
  for (Node& nd : tree.nodes) {
    if (!nd.is_leaf()) continue;
    for (uint32_t k = 0; k < nd.count; ++k) tree.refs[at + k] = in.ids[refs[nd.first + k].id];
    BVHLAB_DCHECK(([&] {
      std::vector<uint32_t> ids(tree.refs.begin() + at, tree.refs.begin() + at + nd.count);
      std::sort(ids.begin(), ids.end());
      return std::adjacent_find(ids.begin(), ids.end()) == ids.end();
    }()));
    nd.first = at;
    at += nd.count;
  }
  tree.spatial_splits = total > n;
}

}  // namespace

uint32_t sbvh_reference_capacity(uint32_t triangles, float budget) {
  const double want = std::floor(double(budget) * double(triangles));
  if (want > double(kMaxSbvhRefs))
    throw InputError("sbvh: budget=" + format_number(budget) + " over " + std::to_string(triangles) +
                     " triangles allows " + format_number(want) + " references, more than the limit of " +
                     std::to_string(kMaxSbvhRefs) + " (node indices are 32-bit); lower the budget");
  return std::max(triangles, uint32_t(want));
}

Tree build_sbvh(const BuildInput& in, const SbvhConfig& cfg, Executor& exec) {
  Tree tree;
  const uint32_t n = in.size();
  if (n == 0) return tree;
  BVHLAB_CHECK(in.scene != nullptr);  // fragments are cut from the triangles themselves
  const uint32_t capacity = sbvh_reference_capacity(n, cfg.budget);
  exec.run([&] { build_into(tree, in, cfg, capacity); });
  return tree;
}

namespace {

BVHLAB_REGISTER(builder_entry<SbvhConfig>(
    "sbvh",
    "spatial split BVH (Stich et al. 2009): binned SAH plus binned spatial splits with unsplitting where object "
    "children overlap; lowest SAH here on scenes of large or long triangles; references repeat (flag bit 0)",
    {
        integer_param(&SbvhConfig::bins, "bins", 4u, kMaxBins,
                      "object (centroid) bins per axis of big nodes (small ones use 8 + n/16), as binned_sah"),
        integer_param(&SbvhConfig::spatial_bins, "spatial_bins", 2u, kMaxBins,
                      "spatial bins per axis of big nodes (small ones use 8 + n/16); each reference is clipped into "
                      "the bins it spans"),
        number_param(&SbvhConfig::alpha, "alpha", 0.f, 1.f,
                     "spatial splits only where the object split's children overlap by more than alpha * SA(root); "
                     "0: everywhere, 1: only where no object split separates the centroids"),
        number_param(&SbvhConfig::budget, "budget", 1.f, 64.f,
                     "at most budget * triangles references in all (memory bound); 1: no room, no spatial splits"),
    },
    [](const BuildContext& ctx, const SbvhConfig& cfg) {
      if (ctx.input.scene == nullptr) {  // a caller's BuildInput without its scene: give it the context's
        BuildInput in = ctx.input;
        in.scene = &ctx.scene;
        return build_sbvh(in, cfg, ctx.exec);
      }
      return build_sbvh(ctx.input, cfg, ctx.exec);
    },
    {.slow = true}));

}  // namespace
}  // namespace bvhlab
