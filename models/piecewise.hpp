// Exact work along a piecewise-linear force-overlap path. The Walton and the paper's laws are
// piecewise linear in the overlap, so the trapezoid rule between kinks is exact: the energy
// ledger of a law is then independent of the time step (only the path's samples matter).
#pragma once

#include <algorithm>
#include <utility>
#include <array>
#include <cmath>

namespace dem {

// Integral of f from a to b; f must be linear between the kinks that fall inside (a, b).
// Kinks outside (a, b) or not finite are ignored.
template <class F, std::size_t N>
double integrate_linear_pieces(F&& f, double a, double b, const std::array<double, N>& kinks) {
  if (a == b) return 0.0;
  std::array<double, N + 2> x{};
  std::size_t n = 0;
  x[n++] = a;
  const double lo = std::min(a, b), hi = std::max(a, b);
  for (double k : kinks)
    if (std::isfinite(k) && k > lo && k < hi) x[n++] = k;
  x[n++] = b;
  const double dir = b > a ? 1.0 : -1.0;  // order the kinks from a to b (insertion: N is tiny)
  for (std::size_t i = 2; i + 1 < n; ++i)
    for (std::size_t k = i; k > 1 && dir * x[k] < dir * x[k - 1]; --k) std::swap(x[k], x[k - 1]);
  double w = 0.0, fp = f(x[0]);
  for (std::size_t i = 1; i < n; ++i) {
    const double fi = f(x[i]);
    w += 0.5 * (fp + fi) * (x[i] - x[i - 1]);
    fp = fi;
  }
  return w;
}

}  // namespace dem
