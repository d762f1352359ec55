#include "builders/detail/radix_sort.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <memory>
#include <vector>

#include "builders/detail/huge_pages.hpp"
#include "core/parallel.hpp"
#include "core/error.hpp"

namespace bvhlab::detail {
namespace {

// 11-bit digits: 2048 counters per chunk still fit L1, and 63-bit keys need 6 passes.
constexpr uint32_t kMaxDigitBits = 11;
// Chunks of at least this many keys keep the per-chunk histogram cost negligible.
constexpr size_t kMinChunk = size_t(1) << 15;
constexpr size_t kMaxChunks = 64;

// Returns the array that holds the sorted keys (and values): `keys` or the scratch.
template <bool kWithValues>
const uint64_t* radix_sort_impl(uint64_t* keys, uint32_t* values, uint64_t* key_scratch, size_t n, uint32_t lo_bit,
                                uint32_t hi_bit, bool copy_back) {
  BVHLAB_CHECK_LE(hi_bit, 64u);
  BVHLAB_CHECK_LE(lo_bit, hi_bit);
  if (n < 2 || lo_bit == hi_bit) return keys;

  const uint32_t bits = hi_bit - lo_bit;
  const uint32_t passes = (bits + kMaxDigitBits - 1) / kMaxDigitBits;
  const size_t chunks = std::clamp<size_t>(n / kMinChunk, 1, kMaxChunks);
  const size_t chunk_len = (n + chunks - 1) / chunks;

  // Uninitialized and on huge pages: the scatter writes every slot, and a zero-fill
  // with 4 KiB page faults would cost more than a pass.
  HugeBuffer<uint64_t> key_tmp;
  if (!key_scratch) {
    key_tmp = huge_buffer<uint64_t>(n);
    key_scratch = key_tmp.get();
  }
  const auto val_tmp = huge_buffer<uint32_t>(kWithValues ? n : 0);
  std::vector<size_t> offsets;

  uint64_t* src_k = keys;
  uint64_t* dst_k = key_scratch;
  uint32_t* src_v = values;
  uint32_t* dst_v = val_tmp.get();

  uint32_t shift = lo_bit;
  for (uint32_t p = 0; p < passes; ++p) {
    // Spread the bits evenly over the passes (30 bits: 10+10+10, not 11+11+8).
    const uint32_t digit_bits = (bits - (shift - lo_bit) + (passes - p) - 1) / (passes - p);
    const size_t buckets = size_t(1) << digit_bits;
    const uint64_t mask = buckets - 1;
    offsets.assign(chunks * buckets, 0);

    par::for_each_index(chunks, [&](size_t c) {
      size_t* h = offsets.data() + c * buckets;
      const size_t end = std::min(n, (c + 1) * chunk_len);
      for (size_t i = c * chunk_len; i < end; ++i) ++h[(src_k[i] >> shift) & mask];
    });

    // Exclusive prefix over (digit, chunk): chunk c writes digit d after every key
    // of a smaller digit and after chunks < c with digit d.
    size_t sum = 0;
    bool single_digit = false;
    for (size_t d = 0; d < buckets; ++d) {
      size_t digit_total = 0;
      for (size_t c = 0; c < chunks; ++c) {
        size_t& o = offsets[c * buckets + d];
        const size_t cnt = o;
        o = sum;
        sum += cnt;
        digit_total += cnt;
      }
      if (digit_total == n) single_digit = true;
    }
    if (!single_digit) {
      par::for_each_index(chunks, [&](size_t c) {
        size_t* o = offsets.data() + c * buckets;
        const size_t end = std::min(n, (c + 1) * chunk_len);
        for (size_t i = c * chunk_len; i < end; ++i) {
          const size_t pos = o[(src_k[i] >> shift) & mask]++;
          dst_k[pos] = src_k[i];
          if constexpr (kWithValues) dst_v[pos] = src_v[i];
        }
      });
      std::swap(src_k, dst_k);
      if constexpr (kWithValues) std::swap(src_v, dst_v);
    }
    shift += digit_bits;
  }
  if (src_k != keys && copy_back) {  // an odd number of passes ran: copy back
    par::for_range<size_t>(0, n, size_t(1) << 16, [&](const par::Range<size_t>& r) {
      std::copy(src_k + r.begin(), src_k + r.end(), keys + r.begin());
      if constexpr (kWithValues) std::copy(src_v + r.begin(), src_v + r.end(), values + r.begin());
    });
    return keys;
  }
  return src_k;
}

}  // namespace

void radix_sort(uint64_t* keys, size_t n, uint32_t lo_bit, uint32_t hi_bit) {
  radix_sort_impl<false>(keys, nullptr, nullptr, n, lo_bit, hi_bit, true);
}

const uint64_t* radix_sort(uint64_t* keys, uint64_t* scratch, size_t n, uint32_t lo_bit, uint32_t hi_bit) {
  return radix_sort_impl<false>(keys, nullptr, scratch, n, lo_bit, hi_bit, false);
}

void radix_sort(uint64_t* keys, uint32_t* values, size_t n, uint32_t lo_bit, uint32_t hi_bit) {
  radix_sort_impl<true>(keys, values, nullptr, n, lo_bit, hi_bit, true);
}

}  // namespace bvhlab::detail
