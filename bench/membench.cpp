// bvhlab-membench: the machine's memory latency and bandwidth, the two limits a
// traversal of a tree beyond the caches waits on (docs/layouts.md, "Where the time
// goes"). Latency: a dependent walk of one random cycle through a buffer (each load's
// address is the previous load's value, so the loads cannot overlap), in ns per load.
// Bandwidth: a copy loop (memcpy of the buffer's halves) and a read loop (a sum over
// 64-bit words), in GB/s, on the calling thread. Each figure is the median of --runs
// runs, with min and max.
//
//   bvhlab-membench [--mib N] [--runs R]     (default 256 MiB, 5 runs)
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <numeric>
#include <random>
#include <string>
#include <vector>

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

struct Spread {
  double median, min, max;
};

Spread spread(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return {v[v.size() / 2], v.front(), v.back()};
}

}  // namespace

int main(int argc, char** argv) {
  size_t mib = 256;
  int runs = 5;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if ((a == "--mib" || a == "--runs") && i + 1 < argc) {
      const long v = std::strtol(argv[++i], nullptr, 10);
      if (v < 1 || v > 65536) {
        std::fprintf(stderr, "bvhlab-membench: error: %s %s: expected 1..65536\n", a.c_str(), argv[i]);
        return 2;
      }
      if (a == "--mib") mib = size_t(v);
      else runs = int(v);
    } else {
      std::fprintf(stderr, "bvhlab-membench: error: unknown argument '%s' (usage: bvhlab-membench [--mib N] [--runs R])\n",
                   a.c_str());
      return 2;
    }
  }
  const size_t words = mib * (size_t(1) << 20) / sizeof(uint64_t);
  std::vector<uint64_t> buf(words);

  // One random cycle over cache lines (8 words each): line k holds the index of the next.
  const size_t lines = words / 8;
  std::vector<uint64_t> order(lines);
  std::iota(order.begin(), order.end(), 0);
  std::mt19937_64 rng(12345);
  std::shuffle(order.begin() + 1, order.end(), rng);
  for (size_t k = 0; k < lines; ++k) buf[order[k] * 8] = order[(k + 1) % lines] * 8;
  std::vector<double> lat;
  const size_t steps = std::min<size_t>(lines, 20'000'000);
  uint64_t at = 0;
  for (int r = 0; r < runs; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    for (size_t s = 0; s < steps; ++s) at = buf[at];
    lat.push_back(seconds_since(t0) * 1e9 / double(steps));
  }

  std::vector<double> copy, read;
  const size_t half = words / 2;
  uint64_t sum = at;
  for (int r = 0; r < runs; ++r) {
    auto t0 = std::chrono::steady_clock::now();
    std::memcpy(buf.data() + half, buf.data(), half * sizeof(uint64_t));
    // Read plus write: the bytes that cross the memory bus (the write allocates first on
    // most CPUs, which this does not count).
    copy.push_back(2.0 * double(half * sizeof(uint64_t)) / seconds_since(t0) / 1e9);
    t0 = std::chrono::steady_clock::now();
    uint64_t s = 0;
    for (size_t i = 0; i < words; ++i) s += buf[i];
    read.push_back(double(words * sizeof(uint64_t)) / seconds_since(t0) / 1e9);
    sum += s;
  }
  const Spread l = spread(lat), c = spread(copy), rd = spread(read);
  std::printf("{\"buffer_mib\": %zu, \"runs\": %d,\n", mib, runs);
  std::printf(" \"latency_ns\": {\"median\": %.2f, \"min\": %.2f, \"max\": %.2f},\n", l.median, l.min, l.max);
  std::printf(" \"copy_gb_per_s\": {\"median\": %.2f, \"min\": %.2f, \"max\": %.2f},\n", c.median, c.min, c.max);
  std::printf(" \"read_gb_per_s\": {\"median\": %.2f, \"min\": %.2f, \"max\": %.2f},\n", rd.median, rd.min, rd.max);
  std::printf(" \"checksum\": %llu}\n", static_cast<unsigned long long>(sum & 0xffff));
  return 0;
}
