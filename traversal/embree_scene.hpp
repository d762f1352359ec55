// Embree 3's own BVH over a scene (Wald et al. 2014, "Embree: a kernel framework for
// efficient CPU ray tracing", TOG 33(4)): the native baseline that `eval` compares our
// trees against, and the oracle for the primary hits that secondary ray sets start
// from (so ray sets depend on the scene only, never on the tree being judged).
//
// One RTCScene with one RTC_GEOMETRY_TYPE_TRIANGLE geometry holding the included
// triangles as a soup (3 vertices each, no welding: the scene is a soup, docs/scenes.md),
// RTC_SCENE_FLAG_ROBUST (Embree's watertight-leaning mode) or Embree's default flags,
// and the requested build quality. Embree's primID is mapped back to the scene triangle
// index. The robust scene is the reference of hits (and the oracle); the default one,
// what a user of Embree gets without asking, is the speed baseline (4-20 % faster than
// the robust one on this project's machine: docs/evaluation.md).
//
// Debian builds Embree with internal assertions on: a ray it considers invalid aborts
// the process. `embree_accepts` is Embree's own validity rule; rays failing it are
// never passed on and come back as misses, counted in `rejected()`.
#pragma once

#include <embree3/rtcore.h>

#include <atomic>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "core/embree_limits.hpp"
#include "core/executor.hpp"
#include "core/scene.hpp"
#include "traversal/intersect.hpp"
#include "traversal/traverse.hpp"

namespace bvhlab {

// A hit whose triangle the tracer does not report (Embree's rtcOccluded1 only says
// "occluded"); t, u, v are then 0.
inline constexpr uint32_t kHitUnknownTriangle = UINT32_MAX - 1;


enum class EmbreeFlags { Robust, Default };
inline const char* to_string(EmbreeFlags f) { return f == EmbreeFlags::Robust ? "robust" : "default"; }

// The process-wide device (function-local static, created on first use). Throws
// InternalError if Embree cannot create one.
RTCDevice embree_native_device();

// Embree's triangle accelerators a device can be configured to build (its device
// configuration `tri_accel`): "default" (Embree's own choice for this CPU and build
// quality) first, then the explicit ones.
const std::vector<std::string>& embree_accels();
// The device for one of them (one per accelerator and process; "default" is
// embree_native_device()). InputError naming the accelerators for an unknown one.
RTCDevice embree_device_for(const std::string& accel);

// Embree 3 rejects (asserts on) rays with non-finite or huge (> 1.844e18) origin or
// direction components, and tnear > tfar; we also require 0 <= tnear.
bool embree_accepts(const Ray& ray);

class EmbreeScene {
 public:
  // Builds (rtcCommitScene) and records the build time. A scene with no included
  // triangles gives an empty Embree scene whose queries all miss.
  // `accel`: the device's triangle accelerator (embree_accels()).
  explicit EmbreeScene(const Scene& scene, EmbreeQuality quality = EmbreeQuality::Medium,
                       EmbreeFlags flags = EmbreeFlags::Robust, const std::string& accel = "default");
  ~EmbreeScene();
  EmbreeScene(const EmbreeScene&) = delete;
  EmbreeScene& operator=(const EmbreeScene&) = delete;

  double build_ms() const { return build_ms_; }
  // What Embree's allocations grew by from before the geometry to after the commit (its
  // device memory monitor): the vertex and index buffers it holds and its BVH. Exact
  // while no other scene of the same device is built at the same time.
  int64_t memory_bytes() const { return memory_bytes_; }
  EmbreeQuality quality() const { return quality_; }
  EmbreeFlags flags() const { return flags_; }

  Hit closest_hit(const Ray& ray) const;  // rtcIntersect1
  Hit any_hit(const Ray& ray) const;      // rtcOccluded1: tri = kHitUnknownTriangle on a hit

  // Whole ray sets; return wall time in milliseconds of the tracing loop alone.
  double trace(std::span<const Ray> rays, Query q, std::span<Hit> hits) const;  // calling thread
  double trace_parallel(std::span<const Ray> rays, Query q, std::span<Hit> hits, Executor& exec) const;

  // Rays refused by embree_accepts since construction (answered as misses).
  uint64_t rejected() const;

 private:
  RTCScene scene_ = nullptr;
  std::vector<uint32_t> ids_;  // primID -> scene triangle index
  EmbreeQuality quality_;
  EmbreeFlags flags_;
  double build_ms_ = 0.0;
  int64_t memory_bytes_ = 0;
  mutable std::atomic<uint64_t> rejected_{0};
};

}  // namespace bvhlab
