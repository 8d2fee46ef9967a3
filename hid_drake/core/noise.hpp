// Counter-based Gaussian noise of the simulated sensors.
//
// Sample k of noise stream s under seed (key) K is a pure function of (K, s, k): the
// Philox4x64-10 block cipher (Salmon et al., "Parallel random numbers: as easy as 1, 2, 3",
// SC 2011) encrypts the counters (j + 1, k, s, 0), j = 0, 1, ..., under the key (K, 0), the
// same blocks numpy's `Philox(key=K, counter=[0, k, s, 0])` returns, and each block's four
// 64-bit words give four standard normal numbers by the Box-Muller transform.
#pragma once

#include <cstddef>
#include <cstdint>

namespace hid_drake {

struct PhiloxBlock {
  uint64_t word[4];
};

// Philox4x64 with 10 rounds of (counter, key).
PhiloxBlock Philox4x64(const uint64_t counter[4], const uint64_t key[2]);

// size standard normal numbers of sample `sample_index` of noise `stream` under `seed`
// into out[0..size).
void StandardNormals(uint64_t seed, uint64_t stream, uint64_t sample_index, double* out,
                     size_t size);

}  // namespace hid_drake
