// How a scene finds the pairs that may touch: a neighbour policy builds the candidate rows of
// the contact table (contacts.hpp), and the simulator rebuilds them when a grain has moved
// more than half the skin since the last build (Verlet's criterion: until then no pair that
// was farther apart than R_i + R_j + skin can have come into contact).
//
// Rows. Row k lists the candidate partners of grain k (its storage index): the grains j within
// R_k + R_j + skin whose id is larger than k's, sorted by index. Ownership by id, not by index,
// means a re-sort of the grains in memory never swaps the two sides of a contact (and so never
// flips the sign of its normal, spring or force): only indices change. Periodic scenes also
// store, per candidate, which periodic image of j is meant (image_shift, particles.hpp).
//
// Policies: NoPairs (a single grain), Chain (grain k touches only k-1: the column),
// AllPairs (O(N^2) builds, a few grains), CellGrid (O(N): a uniform grid of cells no smaller
// than the largest ordinary contact reach, plus a short list of "large" grains, such as a
// projectile ten times the grain size, that are searched over the cells their reach covers
// instead of inflating every cell).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "particles.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace dem {

struct Candidates {
  std::vector<std::uint32_t> row{0};  // N + 1 offsets into other
  std::vector<std::uint32_t> other;   // partner grain
  std::vector<std::uint8_t> image;    // periodic image of the partner (periodic scenes only)
  std::size_t size() const { return other.size(); }
};

// What a policy is given.
struct NeighbourQuery {
  const Particles& p;
  const Box& box;  // periodic axes: the period; positions are inside [lo, hi) at a build
  std::array<bool, 3> periodic;
  double skin;
};

namespace detail {
// Build rows in parallel, each thread a contiguous block of grains, each row by `fill(k, add)`
// where add(j, image) appends a partner; rows are sorted here, so the result is independent of
// the thread count.
template <class Fill>
void build_rows(std::size_t n, bool images, Candidates& out, Fill&& fill) {
  out.row.assign(n + 1, 0);
  std::vector<std::vector<std::uint64_t>> parts;
#pragma omp parallel if (n > 8192)
  {
#ifdef _OPENMP
    const int T = omp_get_num_threads(), t = omp_get_thread_num();
#else
    const int T = 1, t = 0;
#endif
#pragma omp single
    parts.resize(T);
    const std::size_t lo = n * t / T, hi = n * (t + 1) / T;
    std::vector<std::uint64_t>& mine = parts[t];  // (partner << 8 | image), rows in order
    mine.clear();
    for (std::size_t k = lo; k < hi; ++k) {
      const std::size_t first = mine.size();
      fill(k, [&](std::uint32_t j, std::uint8_t image) { mine.push_back((std::uint64_t(j) << 8) | image); });
      std::sort(mine.begin() + first, mine.end());
      out.row[k + 1] = static_cast<std::uint32_t>(mine.size() - first);
    }
#pragma omp barrier
#pragma omp single
    for (std::size_t k = 0; k < n; ++k) out.row[k + 1] += out.row[k];
    const std::size_t total = out.row[n];
#pragma omp single
    {
      out.other.resize(total);
      out.image.resize(images ? total : 0);
    }
    std::size_t e = out.row[lo];
    for (std::uint64_t packed : mine) {
      out.other[e] = static_cast<std::uint32_t>(packed >> 8);
      if (images) out.image[e] = static_cast<std::uint8_t>(packed & 0xff);
      ++e;
    }
  }
}
}  // namespace detail

// A scene with a single grain, or no grain-grain contact at all.
struct NoPairs {
  static constexpr bool rebuilds = false;  // built once
  static void build(const NeighbourQuery& q, Candidates& out) { out.row.assign(q.p.size() + 1, 0); out.other.clear(); }
};

// Neighbours known in advance: grain k touches only grain k-1 (a stacked column).
struct Chain {
  static constexpr bool rebuilds = false;
  static void build(const NeighbourQuery& q, Candidates& out) {
    const std::size_t n = q.p.size();
    out.row.assign(n + 1, 0);
    out.other.clear();
    for (std::size_t k = 0; k < n; ++k) {
      if (k + 1 < n) out.other.push_back(static_cast<std::uint32_t>(k + 1));
      out.row[k + 1] = static_cast<std::uint32_t>(out.other.size());
    }
  }
};

// Every pair within reach, O(N^2) per build: for scenes of a few grains, and the reference the
// tests hold CellGrid to. Periodic axes: the nearest image (the box is at least three reaches
// wide, so no other can be in reach).
struct AllPairs {
  static constexpr bool rebuilds = true;
  static void build(const NeighbourQuery& q, Candidates& out) {
    const Particles& p = q.p;
    const bool images = q.periodic[0] || q.periodic[1] || q.periodic[2];
    const Vec3 L = q.box.length();
    detail::build_rows(p.size(), images, out, [&](std::size_t i, auto&& add) {
      for (std::size_t j = 0; j < p.size(); ++j) {
        if (p.id[j] <= p.id[i]) continue;
        Vec3 d = p.x[j] - p.x[i];
        int code = 0;
        for (int a = 2; a >= 0; --a) {
          int s = 0;
          if (q.periodic[a]) {
            s = -static_cast<int>(std::lround(d[a] / L[a]));
            d[a] += s * L[a];
          }
          code = 3 * code + (s + 1);
        }
        const double r = p.R[i] + p.R[j] + q.skin;
        if (norm2(d) < r * r) add(static_cast<std::uint32_t>(j), images ? static_cast<std::uint8_t>(code) : no_image);
      }
    });
  }
};

// A uniform grid. Cells are at least 2 R_ord + skin wide, R_ord the largest "ordinary" radius
// (at most 3 times the mean), so ordinary pairs are found in the 27 cells around a grain. A
// grain larger than that is kept out of the grid: its partners are found by scanning every cell
// within its own reach, and pairs of large grains by brute force (there are few).
struct CellGrid {
  static constexpr bool rebuilds = true;

  struct Grid {
    std::array<int, 3> n{1, 1, 1};
    Vec3 lo = Vec3::Zero(), h = Vec3::Ones(), inv_h = Vec3::Ones();
    double R_ord = 0;
    std::vector<std::uint32_t> start, grains;  // counting sort of the ordinary grains by cell
    std::vector<std::uint32_t> large;          // indices of the large grains
    std::vector<std::uint32_t> cell_of;        // per grain (ordinary), its cell

    std::array<int, 3> coords(const Vec3& x) const {
      std::array<int, 3> c;
      for (int a = 0; a < 3; ++a)
        c[a] = std::clamp(static_cast<int>(std::floor((x[a] - lo[a]) * inv_h[a])), 0, n[a] - 1);
      return c;
    }
    std::size_t index(int x, int y, int z) const { return (std::size_t(z) * n[1] + y) * n[0] + x; }
  };

  // Lay the grid over the grains: periodic axes span the box, the others the grains' extent.
  static void lay(const NeighbourQuery& q, Grid& g) {
    const Particles& p = q.p;
    const std::size_t N = p.size();
    double mean = 0;
    for (std::size_t k = 0; k < N; ++k) mean += p.R[k];
    mean /= std::max<std::size_t>(N, 1);
    g.R_ord = 0;
    for (std::size_t k = 0; k < N; ++k)
      if (p.R[k] <= 3 * mean) g.R_ord = std::max(g.R_ord, p.R[k]);
    const double reach = 2 * g.R_ord + q.skin;
    Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
    for (std::size_t k = 0; k < N; ++k) { lo = lo.cwiseMin(p.x[k]); hi = hi.cwiseMax(p.x[k]); }
    for (int a = 0; a < 3; ++a) {
      if (q.periodic[a]) {
        const double L = q.box.hi[a] - q.box.lo[a];
        g.lo[a] = q.box.lo[a];
        g.n[a] = static_cast<int>(std::floor(L / reach));
        if (g.n[a] < 3)
          throw std::invalid_argument("the periodic box is too small along axis " + std::string(1, "xyz"[a]) + ": " +
                                      fmt(L) + " m, at least 3 contact reaches (" + fmt(3 * reach) + " m) are needed");
        g.h[a] = L / g.n[a];
      } else {
        const double extent = std::max(hi[a] - lo[a], 0.0);
        g.lo[a] = lo[a];
        g.n[a] = std::clamp(static_cast<int>(std::floor(extent / reach)), 1, 1 << 20);
        g.h[a] = std::max(extent / g.n[a], reach);
      }
      g.inv_h[a] = 1.0 / g.h[a];
    }
    const std::size_t cells = std::size_t(g.n[0]) * g.n[1] * g.n[2];
    if (cells > 64 * N + 1024)
      throw std::invalid_argument("the grains are spread over " + std::to_string(cells) +
                                  " neighbour cells, more than 64 per grain: some grain has flown far away");
    g.large.clear();
    g.cell_of.assign(N, 0);
    std::vector<std::uint32_t> count(cells + 1, 0);
    for (std::size_t k = 0; k < N; ++k) {
      if (p.R[k] > g.R_ord) { g.large.push_back(static_cast<std::uint32_t>(k)); continue; }
      const auto c = g.coords(p.x[k]);
      g.cell_of[k] = static_cast<std::uint32_t>(g.index(c[0], c[1], c[2]));
      ++count[g.cell_of[k] + 1];
    }
    for (std::size_t c = 0; c < cells; ++c) count[c + 1] += count[c];
    g.start = count;
    g.grains.resize(count[cells]);
    for (std::size_t k = 0; k < N; ++k)
      if (p.R[k] <= g.R_ord) g.grains[count[g.cell_of[k]]++] = static_cast<std::uint32_t>(k);
  }

  // Visit the ordinary grains of the cells within [c - d, c + d] along each axis (wrapped on
  // periodic axes, clipped on the others), with the periodic image each one is seen through.
  template <class Visit>
  static void scan(const Grid& g, const NeighbourQuery& q, const std::array<int, 3>& c,
                   const std::array<int, 3>& d, Visit&& visit) {
    std::array<int, 3> from, to;
    for (int a = 0; a < 3; ++a) {
      from[a] = c[a] - d[a];
      to[a] = c[a] + d[a];
      if (!q.periodic[a]) { from[a] = std::max(from[a], 0); to[a] = std::min(to[a], g.n[a] - 1); }
    }
    for (int z = from[2]; z <= to[2]; ++z)
      for (int y = from[1]; y <= to[1]; ++y)
        for (int x = from[0]; x <= to[0]; ++x) {
          const int X = x, Y = y, Z = z;
          auto wrap = [&](int v, int a, int& shift) {
            shift = v < 0 ? -1 : (v >= g.n[a] ? 1 : 0);
            return v - shift * g.n[a];
          };
          int sx, sy, sz;
          const std::size_t cell = g.index(wrap(X, 0, sx), wrap(Y, 1, sy), wrap(Z, 2, sz));
          const auto image = static_cast<std::uint8_t>((sx + 1) + 3 * (sy + 1) + 9 * (sz + 1));
          for (std::uint32_t e = g.start[cell]; e < g.start[cell + 1]; ++e) visit(g.grains[e], image);
        }
  }

  static void build(const NeighbourQuery& q, Candidates& out, Grid& g) {
    lay(q, g);
    const Particles& p = q.p;
    const bool images = q.periodic[0] || q.periodic[1] || q.periodic[2];
    const Vec3 L = q.box.length();
    auto within = [&](std::size_t i, std::uint32_t j, std::uint8_t image) {
      const Vec3 d = p.x[j] + image_shift(image, L) - p.x[i];
      const double r = p.R[i] + p.R[j] + q.skin;
      return norm2(d) < r * r;
    };
    // Each large grain's reach, in cells along each axis; a periodic reach must not wrap onto
    // the grain's own images (then one pair would be found twice). Checked here, before the
    // threads start (an exception must not leave a parallel region).
    auto reach_cells = [&](std::size_t k) {
      std::array<int, 3> d;
      for (int a = 0; a < 3; ++a)
        d[a] = static_cast<int>(std::ceil((p.R[k] + g.R_ord + q.skin) * g.inv_h[a]));
      return d;
    };
    for (std::uint32_t k : g.large) {
      const auto d = reach_cells(k);
      for (int a = 0; a < 3; ++a)
        if (q.periodic[a] && 2 * d[a] + 1 > g.n[a])
          throw std::invalid_argument("a grain of radius " + fmt(p.R[k]) +
                                      " m reaches around the periodic box along " + std::string(1, "xyz"[a]) +
                                      ": the box must be wider than 2 (R + R_grains + skin) plus a cell");
    }
    // The images a pair can be seen through: shifts along the periodic axes only (along the
    // others the box length means nothing: a grain near the floor shifted by it could land on
    // a projectile above the bed).
    std::vector<std::uint8_t> shifts;
    for (int sz = -1; sz <= 1; ++sz)
      for (int sy = -1; sy <= 1; ++sy)
        for (int sx = -1; sx <= 1; ++sx)
          if ((sx == 0 || q.periodic[0]) && (sy == 0 || q.periodic[1]) && (sz == 0 || q.periodic[2]))
            shifts.push_back(static_cast<std::uint8_t>((sx + 1) + 3 * (sy + 1) + 9 * (sz + 1)));
    auto large_pairs = [&](std::size_t i, auto&& add) {  // brute force over the large grains
      for (std::uint32_t L_k : g.large) {
        if (p.id[L_k] <= p.id[i]) continue;
        if (!images) { if (within(i, L_k, no_image)) add(L_k, no_image); continue; }
        for (std::uint8_t im : shifts)
          if (within(i, L_k, im)) { add(L_k, im); break; }  // at most one image is in reach
      }
    };
    detail::build_rows(p.size(), images, out, [&](std::size_t i, auto&& add) {
      const auto ci = g.coords(p.x[i]);
      const bool large = p.R[i] > g.R_ord;
      const std::array<int, 3> d = large ? reach_cells(i) : std::array<int, 3>{1, 1, 1};
      scan(g, q, ci, d, [&](std::uint32_t j, std::uint8_t image) {
        if (p.id[j] > p.id[i] && within(i, j, image)) add(j, image);
      });
      large_pairs(i, add);
    });
  }

  // The memory order: grains close in space end up close in memory. First the ordinary grains
  // are cut in two at the median along the axis whose cut is smallest (a periodic axis is cut
  // by two planes); within each half, a Morton (Z-order) curve of the cells. Large grains go
  // last. Ties keep their current order.
  //   Why the cut: threads take contiguous blocks of grains, and a grain whose partners lie in
  // another block has its lines pass between the cores twice a step (the other core reads its
  // position and velocities in the slot loop, its own core then writes them), at 100 - 400 ns
  // a line on these hosts. A Morton curve alone cut the 20k bed between two blocks along a
  // staircase of cells that 1547 grains touched; the median cut makes it a plane, 704 (README,
  // "Two threads"). The cut does not depend on the thread count, so neither do the results.
  // One cut only: cutting each half again, three levels deep (eight pieces, for 4 or 8
  // threads), cost the paper's model 4 - 7 % at 320k on one thread.
  static std::vector<std::uint32_t> space_filling_order(const NeighbourQuery& q, const Grid& g) {
    const Particles& p = q.p;
    auto spread = [](std::uint64_t v) {  // 21 bits -> every third bit
      v &= 0x1fffff;
      v = (v | v << 32) & 0x1f00000000ffffULL;
      v = (v | v << 16) & 0x1f0000ff0000ffULL;
      v = (v | v << 8) & 0x100f00f00f00f00fULL;
      v = (v | v << 4) & 0x10c30c30c30c30c3ULL;
      v = (v | v << 2) & 0x1249249249249249ULL;
      return v;
    };
    struct Key {
      std::uint8_t half;   // 0 below the cut, 1 above, 2 a large grain
      std::uint64_t code;  // Morton code of the cell
      std::uint32_t k;
      bool operator<(const Key& o) const {
        if (half != o.half) return half < o.half;
        if (code != o.code) return code < o.code;
        return k < o.k;
      }
    };
    std::vector<Key> key(p.size());
    std::vector<std::uint32_t> ordinary;
    for (std::size_t k = 0; k < p.size(); ++k) {
      key[k] = {2, ~std::uint64_t(0), static_cast<std::uint32_t>(k)};
      if (p.R[k] <= g.R_ord) {
        const auto c = g.coords(p.x[k]);
        key[k] = {0, spread(c[0]) | spread(c[1]) << 1 | spread(c[2]) << 2, static_cast<std::uint32_t>(k)};
        ordinary.push_back(static_cast<std::uint32_t>(k));
      }
    }
    // The grid spans the period along a periodic axis and the grains along the others (lay).
    int axis = 0;
    double smallest = 1e300;
    for (int a = 0; a < 3; ++a) {
      const int b = (a + 1) % 3, c = (a + 2) % 3;
      const double cut = (q.periodic[a] ? 2.0 : 1.0) * (g.n[b] * g.h[b]) * (g.n[c] * g.h[c]);
      if (cut < smallest) { smallest = cut; axis = a; }
    }
    const auto mid = ordinary.begin() + ordinary.size() / 2;
    std::nth_element(ordinary.begin(), mid, ordinary.end(), [&](std::uint32_t i, std::uint32_t j) {
      return p.x[i][axis] < p.x[j][axis] || (p.x[i][axis] == p.x[j][axis] && i < j);
    });
    for (auto k = mid; k != ordinary.end(); ++k) key[*k].half = 1;
    std::sort(key.begin(), key.end());
    std::vector<std::uint32_t> order(p.size());
    for (std::size_t k = 0; k < p.size(); ++k) order[k] = key[k].k;
    return order;
  }
};

}  // namespace dem
