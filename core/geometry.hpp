// Geometry primitives shared by every part of bvhlab: Vec3, Aabb, Ray, Triangle.
// float32 throughout, because the tree format (docs/tree-format.md) stores float boxes and
// the builders and traversal must agree with it bit for bit.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace bvhlab {

struct Vec3 {
  float x = 0.f, y = 0.f, z = 0.f;

  constexpr Vec3() = default;
  constexpr Vec3(float x_, float y_, float z_) : x(x_), y(y_), z(z_) {}
  constexpr explicit Vec3(float s) : x(s), y(s), z(s) {}

  constexpr float operator[](int i) const { return i == 0 ? x : (i == 1 ? y : z); }
  float& operator[](int i) { return i == 0 ? x : (i == 1 ? y : z); }

  friend constexpr Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
  friend constexpr Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
  friend constexpr Vec3 operator-(Vec3 a) { return {-a.x, -a.y, -a.z}; }
  friend constexpr Vec3 operator*(Vec3 a, Vec3 b) { return {a.x * b.x, a.y * b.y, a.z * b.z}; }
  friend constexpr Vec3 operator*(Vec3 a, float s) { return {a.x * s, a.y * s, a.z * s}; }
  friend constexpr Vec3 operator*(float s, Vec3 a) { return a * s; }
  friend constexpr Vec3 operator/(Vec3 a, float s) { return {a.x / s, a.y / s, a.z / s}; }
  friend constexpr bool operator==(Vec3 a, Vec3 b) { return a.x == b.x && a.y == b.y && a.z == b.z; }
  friend constexpr bool operator!=(Vec3 a, Vec3 b) { return !(a == b); }
};

inline Vec3 min(Vec3 a, Vec3 b) { return {std::min(a.x, b.x), std::min(a.y, b.y), std::min(a.z, b.z)}; }
inline Vec3 max(Vec3 a, Vec3 b) { return {std::max(a.x, b.x), std::max(a.y, b.y), std::max(a.z, b.z)}; }
inline float dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline Vec3 cross(Vec3 a, Vec3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline float length(Vec3 a) { return std::sqrt(dot(a, a)); }
inline Vec3 normalize(Vec3 a) { return a / length(a); }
inline bool is_finite(Vec3 a) { return std::isfinite(a.x) && std::isfinite(a.y) && std::isfinite(a.z); }

// Full surface area of a box with these extents, in double. SAH ratios need only half,
// but the metric reports full areas so numbers compare with other tools; double keeps
// boxes near 1e18 from overflowing float. Every area in bvhlab goes through this, so
// the builders' cost terms and the SAH metric agree bit for bit.
inline double surface_area(double ex, double ey, double ez) { return 2.0 * (ex * ey + ey * ez + ez * ex); }

// Axis-aligned box. The default box is empty (min = +inf, max = -inf) so that
// extending it by anything yields that thing.
struct Aabb {
  Vec3 min{std::numeric_limits<float>::infinity()};
  Vec3 max{-std::numeric_limits<float>::infinity()};

  static Aabb empty() { return {}; }
  static Aabb of_point(Vec3 p) { return {p, p}; }

  void extend(Vec3 p) { min = bvhlab::min(min, p); max = bvhlab::max(max, p); }
  void extend(const Aabb& b) { min = bvhlab::min(min, b.min); max = bvhlab::max(max, b.max); }

  bool is_empty() const { return !(min.x <= max.x && min.y <= max.y && min.z <= max.z); }
  Vec3 extent() const { return max - min; }
  Vec3 center() const { return (min + max) * 0.5f; }
  int largest_axis() const {
    Vec3 e = extent();
    return (e.x >= e.y && e.x >= e.z) ? 0 : (e.y >= e.z ? 1 : 2);
  }
  double area() const {
    if (is_empty()) return 0.0;
    return surface_area(double(max.x) - min.x, double(max.y) - min.y, double(max.z) - min.z);
  }
  bool contains(const Aabb& b) const {
    return min.x <= b.min.x && min.y <= b.min.y && min.z <= b.min.z &&
           max.x >= b.max.x && max.y >= b.max.y && max.z >= b.max.z;
  }
  bool contains(Vec3 p) const {
    return min.x <= p.x && min.y <= p.y && min.z <= p.z && max.x >= p.x && max.y >= p.y && max.z >= p.z;
  }
  friend bool operator==(const Aabb& a, const Aabb& b) { return a.min == b.min && a.max == b.max; }
};

inline Aabb merge(Aabb a, const Aabb& b) { a.extend(b); return a; }

struct Triangle {
  Vec3 v0, v1, v2;

  Aabb bounds() const {
    Aabb b = Aabb::of_point(v0);
    b.extend(v1);
    b.extend(v2);
    return b;
  }
  // Centroid as the box center, not the vertex mean: builders that split on the
  // centroid then agree with the box they store, and it is what Embree and
  // madmann91/bvh use for their primitive references.
  Vec3 centroid() const { return bounds().center(); }
  bool is_finite() const { return bvhlab::is_finite(v0) && bvhlab::is_finite(v1) && bvhlab::is_finite(v2); }
};

struct Ray {
  Vec3 org;
  Vec3 dir;
  float tmin = 0.f;
  float tmax = std::numeric_limits<float>::infinity();
};

}  // namespace bvhlab

namespace bvhlab {
inline Vec3 abs_vec(Vec3 a) { return {std::fabs(a.x), std::fabs(a.y), std::fabs(a.z)}; }
}  // namespace bvhlab
