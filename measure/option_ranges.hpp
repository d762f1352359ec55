// The ranges of the numeric options that both the CLI (cli/*.cpp) and the
// Python module (python/module.cpp) take, declared once so the two cannot drift, and
// the one check both apply: CLI11's Range message, which also refuses NaN (a NaN
// compares false with both bounds, so CLI::Range lets it through).
#pragma once

#include <CLI/CLI.hpp>

#include <cstdint>
#include <string>

#include "core/executor.hpp"

namespace bvhlab {

template <class T>
struct OptionRange {
  T min, max;
};

inline constexpr OptionRange<unsigned> kThreadsRange{0u, kMaxThreads};
inline constexpr OptionRange<unsigned> kWidthRange{1u, 8192u};
inline constexpr OptionRange<uint32_t> kExactRaysRange{0u, 1u << 24};
inline constexpr OptionRange<float> kCtRange{0.f, 1e6f};
inline constexpr OptionRange<float> kCiRange{1e-6f, 1e6f};

// Empty when `input` reads as a T within r; else CLI11's "Value INPUT not in range MIN to MAX".
template <class T>
std::string range_error(const OptionRange<T>& r, std::string input) {
  T v{};
  if (!CLI::detail::lexical_cast(input, v) || !(v >= r.min && v <= r.max))
    return "Value " + input + " not in range " + std::to_string(r.min) + " to " + std::to_string(r.max);
  return {};
}

// For ->check(): range_error, with CLI::Range's description in --help.
template <class T>
CLI::Validator range_check(const OptionRange<T>& r) {
  return CLI::Validator([r](std::string& in) { return range_error(r, in); },
                        CLI::Range(r.min, r.max).get_description());
}

}  // namespace bvhlab
