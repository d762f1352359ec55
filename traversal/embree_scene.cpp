// Embree 3 native scene: see embree_scene.hpp.
#include "traversal/embree_scene.hpp"
#include "core/parallel.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <map>
#include <mutex>
#include <cmath>
#include <sstream>

#include "core/error.hpp"

namespace bvhlab {

namespace {

constexpr size_t kRayGrain = 256;

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

void check_device(RTCDevice dev, const char* what) {
  const RTCError e = rtcGetDeviceError(dev);
  if (e != RTC_ERROR_NONE) {
    std::ostringstream os;
    os << "Embree error " << int(e) << " in " << what;
    throw InternalError(os.str());
  }
}

bool component_ok(float x) { return std::isfinite(x) && std::fabs(x) <= kEmbreeLargest; }

RTCRay to_rtc(const Ray& r) {
  RTCRay ray;
  ray.org_x = r.org.x; ray.org_y = r.org.y; ray.org_z = r.org.z;
  ray.tnear = r.tmin;
  ray.dir_x = r.dir.x; ray.dir_y = r.dir.y; ray.dir_z = r.dir.z;
  ray.time = 0.f;
  ray.tfar = r.tmax;
  ray.mask = 0xFFFFFFFFu;
  ray.id = 0;
  ray.flags = 0;
  return ray;
}

}  // namespace

namespace {

// Bytes Embree's devices hold, counted by their memory monitor callbacks.
std::atomic<int64_t> embree_bytes{0};

bool count_bytes(void*, ssize_t bytes, bool) {
  embree_bytes.fetch_add(int64_t(bytes), std::memory_order_relaxed);
  return true;
}

RTCDevice new_device(const std::string& accel) {
  const std::string config = accel == "default" ? "" : "tri_accel=" + accel;
  RTCDevice d = rtcNewDevice(config.empty() ? nullptr : config.c_str());
  if (!d)
    throw InternalError("Embree: rtcNewDevice(\"" + config + "\") failed (error " +
                        std::to_string(int(rtcGetDeviceError(nullptr))) + ")");
  rtcSetDeviceMemoryMonitorFunction(d, count_bytes, nullptr);
  return d;
}

}  // namespace

RTCDevice embree_native_device() {
  // One device per process: devices own thread pools and are expensive to create.
  static RTCDevice device = new_device("default");
  return device;
}

const std::vector<std::string>& embree_accels() {
  static const std::vector<std::string> all{"default",          "bvh4.triangle4",  "bvh4.triangle4v",
                                            "bvh4.triangle4i",  "bvh8.triangle4",  "bvh8.triangle4v",
                                            "bvh8.triangle4i",  "qbvh4.triangle4i", "qbvh8.triangle4i"};
  return all;
}

RTCDevice embree_device_for(const std::string& accel) {
  const auto& all = embree_accels();
  if (std::find(all.begin(), all.end(), accel) == all.end()) {
    std::string names;
    for (const std::string& a : all) names += (names.empty() ? "" : ", ") + a;
    throw InputError("Embree accelerator '" + accel + "': unknown; one of " + names);
  }
  if (accel == "default") return embree_native_device();
  static std::mutex m;
  static std::map<std::string, RTCDevice> devices;
  std::lock_guard<std::mutex> lock(m);
  auto it = devices.find(accel);
  if (it == devices.end()) it = devices.emplace(accel, new_device(accel)).first;
  return it->second;
}

bool embree_accepts(const Ray& r) {
  return component_ok(r.org.x) && component_ok(r.org.y) && component_ok(r.org.z) && component_ok(r.dir.x) &&
         component_ok(r.dir.y) && component_ok(r.dir.z) && r.tmin >= 0.f && !std::isnan(r.tmax) && r.tmin <= r.tmax;
}

EmbreeScene::EmbreeScene(const Scene& scene, EmbreeQuality quality, EmbreeFlags flags, const std::string& accel)
    : quality_(quality), flags_(flags) {
  RTCDevice dev = embree_device_for(accel);
  const int64_t bytes_before = embree_bytes.load();
  ids_.reserve(scene.included_count());
  for (uint32_t i = 0, e = 0; i < scene.triangle_count(); ++i) {
    if (e < scene.excluded.size() && scene.excluded[e] == i) { ++e; continue; }
    ids_.push_back(i);
  }

  scene_ = rtcNewScene(dev);
  check_device(dev, "rtcNewScene");
  rtcSetSceneFlags(scene_, flags == EmbreeFlags::Robust ? RTC_SCENE_FLAG_ROBUST : RTC_SCENE_FLAG_NONE);
  const RTCBuildQuality bq = quality == EmbreeQuality::Low    ? RTC_BUILD_QUALITY_LOW
                             : quality == EmbreeQuality::High ? RTC_BUILD_QUALITY_HIGH
                                                              : RTC_BUILD_QUALITY_MEDIUM;
  rtcSetSceneBuildQuality(scene_, bq);
  if (!ids_.empty()) {
    RTCGeometry geom = rtcNewGeometry(dev, RTC_GEOMETRY_TYPE_TRIANGLE);
    rtcSetGeometryBuildQuality(geom, bq);
    const size_t n = ids_.size();
    // rtcSetNewGeometryBuffer pads the allocation as Embree's SIMD loads require.
    auto* verts = static_cast<float*>(
        rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), 3 * n));
    auto* idx = static_cast<uint32_t*>(
        rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(uint32_t), n));
    check_device(dev, "rtcSetNewGeometryBuffer");
    for (size_t k = 0; k < n; ++k) {
      const Triangle& t = scene.triangles[ids_[k]];
      const Vec3 v[3] = {t.v0, t.v1, t.v2};
      for (int j = 0; j < 3; ++j) {
        verts[9 * k + 3 * j + 0] = v[j].x;
        verts[9 * k + 3 * j + 1] = v[j].y;
        verts[9 * k + 3 * j + 2] = v[j].z;
        idx[3 * k + j] = uint32_t(3 * k + j);
      }
    }
    rtcCommitGeometry(geom);
    rtcAttachGeometryByID(scene_, geom, 0);
    rtcReleaseGeometry(geom);
  }
  // build_ms is the commit alone (what Embree users time as the build), not the buffer copy.
  const auto t0 = std::chrono::steady_clock::now();
  rtcCommitScene(scene_);
  check_device(dev, "rtcCommitScene");
  build_ms_ = ms_since(t0);
  memory_bytes_ = embree_bytes.load() - bytes_before;
}

EmbreeScene::~EmbreeScene() {
  if (scene_) rtcReleaseScene(scene_);
}

uint64_t EmbreeScene::rejected() const { return rejected_.load(std::memory_order_relaxed); }

namespace {
// Both queries' prologue: a ray Embree would abort on is never passed to it; it is
// answered as a miss and counted, so that no rate is reported over it.
bool refuse_and_count(const Ray& r, std::atomic<uint64_t>& rejected) {
  if (embree_accepts(r)) return false;
  rejected.fetch_add(1, std::memory_order_relaxed);
  return true;
}
}  // namespace

Hit EmbreeScene::closest_hit(const Ray& r) const {
  if (refuse_and_count(r, rejected_)) return Hit{};
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh;
  rh.ray = to_rtc(r);
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(scene_, &ctx, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return Hit{};
  return Hit{ids_[rh.hit.primID], rh.ray.tfar, rh.hit.u, rh.hit.v};
}

Hit EmbreeScene::any_hit(const Ray& r) const {
  if (refuse_and_count(r, rejected_)) return Hit{};
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRay ray = to_rtc(r);
  rtcOccluded1(scene_, &ctx, &ray);
  // Embree marks an occluded ray by setting tfar to -inf.
  if (ray.tfar == -std::numeric_limits<float>::infinity()) return Hit{kHitUnknownTriangle, 0.f, 0.f, 0.f};
  return Hit{};
}

double EmbreeScene::trace(std::span<const Ray> rays, Query q, std::span<Hit> hits) const {
  BVHLAB_CHECK_EQ(rays.size(), hits.size());
  const auto t0 = std::chrono::steady_clock::now();
  if (q == Query::AnyHit)
    for (size_t i = 0; i < rays.size(); ++i) hits[i] = any_hit(rays[i]);
  else
    for (size_t i = 0; i < rays.size(); ++i) hits[i] = closest_hit(rays[i]);
  return ms_since(t0);
}

double EmbreeScene::trace_parallel(std::span<const Ray> rays, Query q, std::span<Hit> hits, Executor& exec) const {
  BVHLAB_CHECK_EQ(rays.size(), hits.size());
  const auto t0 = std::chrono::steady_clock::now();
  exec.run_embree([&] {
    par::for_range<size_t>(0, rays.size(), par::kGrainRays, [&](const par::Range<size_t>& br) {
      if (q == Query::AnyHit)
        for (size_t i = br.begin(); i < br.end(); ++i) hits[i] = any_hit(rays[i]);
      else
        for (size_t i = br.begin(); i < br.end(); ++i) hits[i] = closest_hit(rays[i]);
    });
  });
  return ms_since(t0);
}

}  // namespace bvhlab
