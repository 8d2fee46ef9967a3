#include "noise.hpp"

#include <cmath>

namespace hid_drake {
namespace {

constexpr uint64_t kMultiplier0 = 0xD2E7470EE14C6C93ULL;
constexpr uint64_t kMultiplier1 = 0xCA5A826395121157ULL;
constexpr uint64_t kWeyl0 = 0x9E3779B97F4A7C15ULL;  // golden ratio
constexpr uint64_t kWeyl1 = 0xBB67AE8584CAA73BULL;  // sqrt(3) - 1
constexpr double kTwoPi = 6.283185307179586476925286766559;

inline void MultiplyHighLow(uint64_t a, uint64_t b, uint64_t& high, uint64_t& low) {
  const unsigned __int128 product = static_cast<unsigned __int128>(a) * b;
  high = static_cast<uint64_t>(product >> 64);
  low = static_cast<uint64_t>(product);
}

// A uniform number in (0, 1]: the word's top 53 bits, plus one unit.
inline double OpenClosedUniform(uint64_t word) {
  return (static_cast<double>(word >> 11) + 1.0) * 0x1.0p-53;
}

}  // namespace

PhiloxBlock Philox4x64(const uint64_t counter[4], const uint64_t key[2]) {
  uint64_t c0 = counter[0], c1 = counter[1], c2 = counter[2], c3 = counter[3];
  uint64_t k0 = key[0], k1 = key[1];
  for (int round = 0; round < 10; ++round) {
    if (round > 0) {
      k0 += kWeyl0;
      k1 += kWeyl1;
    }
    uint64_t high0, low0, high1, low1;
    MultiplyHighLow(kMultiplier0, c0, high0, low0);
    MultiplyHighLow(kMultiplier1, c2, high1, low1);
    c0 = high1 ^ c1 ^ k0;
    c1 = low1;
    c2 = high0 ^ c3 ^ k1;
    c3 = low0;
  }
  return PhiloxBlock{{c0, c1, c2, c3}};
}

void StandardNormals(uint64_t seed, uint64_t stream, uint64_t sample_index, double* out,
                     size_t size) {
  const uint64_t key[2] = {seed, 0};
  for (size_t start = 0, block_index = 0; start < size; start += 4, ++block_index) {
    const uint64_t counter[4] = {block_index + 1, sample_index, stream, 0};
    const PhiloxBlock block = Philox4x64(counter, key);
    for (int pair = 0; pair < 2; ++pair) {
      // Box-Muller: (u1, u2) in (0, 1]^2 -> two independent N(0, 1)
      const double radius = std::sqrt(-2.0 * std::log(OpenClosedUniform(block.word[2 * pair])));
      const double angle = kTwoPi * OpenClosedUniform(block.word[2 * pair + 1]);
      const size_t i = start + 2 * pair;
      if (i < size) out[i] = radius * std::cos(angle);
      if (i + 1 < size) out[i + 1] = radius * std::sin(angle);
    }
  }
}

}  // namespace hid_drake
