// What more than one part of bvhlab must know of Embree 3: its three build qualities
// (the rtcBuildBVH builders and the native scene use the same names) and the largest
// coordinate it accepts.
#pragma once

#include <string>

namespace bvhlab {

enum class EmbreeQuality { Low, Medium, High };

inline std::string to_string(EmbreeQuality q) {
  switch (q) {
    case EmbreeQuality::Low: return "low";
    case EmbreeQuality::Medium: return "medium";
    case EmbreeQuality::High: return "high";
  }
  return "?";
}

// FLT_LARGE: Embree bounds ray components and the boxes it builds over by this (its
// binned builders abort on an internal assertion near 1e37, measured).
inline constexpr float kEmbreeLargest = 1.844e18f;

}  // namespace bvhlab
