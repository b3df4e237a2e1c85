// How a scene finds the pairs that may touch. Each policy lists candidate pairs (i < j) in
// ascending order; the simulator keeps only those that overlap. Ascending order makes the
// merge with last step's contacts linear and the force sums independent of thread count.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include "particles.hpp"

namespace dem {

using PairList = std::vector<std::pair<std::uint32_t, std::uint32_t>>;

// Every pair that overlaps: O(N^2), for scenes of a few grains.
struct AllPairs {
  static void candidates(const Particles& p, PairList& out) {
    out.clear();
    const auto n = static_cast<std::uint32_t>(p.size());
    for (std::uint32_t i = 0; i < n; ++i)
      for (std::uint32_t j = i + 1; j < n; ++j) {
        const double r = p.R[i] + p.R[j];
        if ((p.x[j] - p.x[i]).squaredNorm() < r * r) out.emplace_back(i, j);
      }
  }
};

// Neighbours known in advance: grain k touches only grain k-1 (a stacked column).
struct Chain {
  static void candidates(const Particles& p, PairList& out) {
    out.clear();
    for (std::uint32_t k = 1; k < p.size(); ++k) out.emplace_back(k - 1, k);
  }
};

// A scene with a single grain, or no grain-grain contact at all.
struct NoPairs {
  static void candidates(const Particles&, PairList& out) { out.clear(); }
};

}  // namespace dem
