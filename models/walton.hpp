// Walton-Braun force, Eqs. (12)-(15), calibrated by Eq. (24).
//
// Loading along k(1) xi (plastic), unloading and elastic reloading along lines of slope
// k(2a) > k(1) (Fig. 2, left). The elastic line is kept as a point (ax, af) and the slope
// k2: Eq. (13) with (xi^M, phi^M) the last reversal.
//
// One reading of Eq. (13) is fixed here: a reversal inside the force-free zone (unloaded
// below the plastic overlap xi^M - phi^M/k2, where phi = max(...,0) = 0) does not move the
// elastic line; reloading then starts at the plastic overlap. Taken literally, Eq. (13)
// would anchor the line at (xi, 0) and shift the plastic deformation back. A reversal with
// positive force lies on the current line anyway, so only the force-free case differs.
//
// Eq. (24) sets t_c as the duration of the force: the grains keep overlapping for another
// 2 t_c (1 - e)/(pi e) after the force has vanished (README, "Walton: duration").
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>

#include "common.hpp"
#include "piecewise.hpp"
#include "scalar_tangential.hpp"

namespace dem {

// Bookkeeping (the energy ledger and the reversal count) is kept only when asked for; the path
// itself needs the last point, the elastic line and the direction.
template <bool Bookkeeping = true>
struct WaltonLawT {
  struct Coeffs {
    double k1, k2;  // loading and elastic slopes of this contact (N/m)
  };
  struct Path {
    double xi = 0, phi = 0;  // last point of the path
    double ax = 0, af = 0;   // a point of the current elastic line (slope k2)
    bool unloading = false;
    Branch branch = Branch::loading;
  };
  struct Book : Path {
    int reversals = 0;
    Ledger ledger;
  };
  using State = std::conditional_t<Bookkeeping, Book, Path>;

  DEM_HOT static double line(const Coeffs& c, const State& s, double x) { return s.af + c.k2 * (x - s.ax); }

  // Both branches, then a select: in a settled bed about half the contacts unload at any time,
  // in no pattern a branch predictor can learn.
  DEM_HOT static double force_at(const Coeffs& c, const State& s, double x) {
    const double l = line(c, s, x);
    const double unloading = std::max(l, 0.0), loading = std::max(0.0, std::min(l, c.k1 * x));
    return s.unloading ? unloading : loading;  // Eq. (12)
  }

  // Move the path to overlap x (one monotone piece), return the force there.
  DEM_HOT static double advance(const Coeffs& c, State& s, double x) {
    const bool up = x > s.xi, down = x < s.xi;
    // A reversal is rare: one well-predicted test (a select, then a jump), rather than two on the
    // unpredictable s.unloading.
    if (s.unloading ? up : down) [[unlikely]] {
      if constexpr (Bookkeeping) ++s.reversals;
      if (down && s.phi > 0.0) { s.ax = s.xi; s.af = s.phi; }
      s.unloading = down;
    }
    if constexpr (Bookkeeping) {
      const double nan = std::numeric_limits<double>::quiet_NaN();
      const std::array<double, 2> kinks{
          c.k2 != c.k1 ? (s.af - c.k2 * s.ax) / (c.k1 - c.k2) : nan,  // elastic line meets k1 xi
          s.ax - s.af / c.k2};                                          // elastic line meets 0
      const double dw = integrate_linear_pieces([&](double q) { return force_at(c, s, q); },
                                                s.xi, x, kinks);
      s.ledger.add(dw, up);
    }
    s.xi = x;
    s.phi = force_at(c, s, x);
    if constexpr (Bookkeeping) s.ledger.stored = 0.5 * s.phi * s.phi / c.k2;  // the elastic line down to zero force
    const Branch up_branch = line(c, s, x) < c.k1 * x ? Branch::reloading : Branch::loading;
    const Branch moving = s.unloading ? Branch::unloading : up_branch;
    s.branch = s.phi <= 0.0 ? Branch::force_free : moving;
    return s.phi;
  }

  // A fresh path through (x, k1 x) of the virgin loading line (sliding, or a new spring).
  static void restart_at(const Coeffs& c, State& s, double x) {
    s.xi = x;
    s.phi = c.k1 * x;
    s.ax = s.af = 0.0;
    s.unloading = false;
    s.branch = x > 0 ? Branch::loading : Branch::none;
    if constexpr (Bookkeeping) s.ledger.stored = 0.5 * s.phi * s.phi / c.k2;
  }
};
using WaltonLaw = WaltonLawT<>;

// Slopes per unit effective mass (Eq. 24): k = kappa m_eff (normal), kappa m_t (tangential).
struct WaltonParams {
  double k1n = 0, k2n = 0, k1t = 0, k2t = 0, mu = 0;

  static WaltonParams calibrate(const ContactSpec& s, bool tangential = true) {
    validate_common(s, tangential);
    auto k1 = [&](double e) { const double w = pi * (1.0 + e) / (2.0 * s.t_c); return w * w; };
    WaltonParams p;
    p.k1n = k1(s.e_n);
    p.k2n = p.k1n / (s.e_n * s.e_n);
    p.k1t = k1(s.e_t);
    p.k2t = p.k1t / (s.e_t * s.e_t);
    p.mu = s.mu;
    return p;
  }
};

template <bool Bookkeeping = true>
struct WaltonT {
  static constexpr const char* name = "walton";
  static constexpr bool needs_rate = false;
  static constexpr bool hysteretic = true;
  static constexpr bool bookkeeping = Bookkeeping;
  template <bool B> using variant = WaltonT<B>;
  using Law = WaltonLawT<Bookkeeping>;

  using Params = WaltonParams;

  using NormalState = typename Law::State;
  using TangentialState = typename Law::State;

  static typename Law::Coeffs normal_coeffs(const Params& p, double m_eff) {
    return {p.k1n * m_eff, p.k2n * m_eff};
  }

  DEM_HOT static double normal_force(const Params& p, NormalState& s, const NormalGeometry& g) {
    return Law::advance(normal_coeffs(p, g.m_eff), s, g.overlap);
  }

  DEM_HOT static Vec3 tangential_force(const Params& p, TangentialState& s, TangentialGeometry& g,
                               double normal_force) {
    return ScalarTangential<Law>::force({p.k1t * g.m_t, p.k2t * g.m_t}, s, g,
                                              coulomb_limit(p.mu, normal_force));
  }

  // Per-contact output (ParaView): the branch of Fig. 2 (legend in common.hpp).
  template <class Out> static void output(const NormalState& s, Out&& out) {
    out("branch", static_cast<int>(s.branch), true);
    if constexpr (Bookkeeping) out("reversals", s.reversals, true);
  }
  template <class Out> static void output_tangential(const TangentialState& s, Out&& out) {
    out("tangential_branch", static_cast<int>(s.branch), true);
  }

  // The plastic overlap: the force of the current unloading vanishes there.
  static double release_overlap(const Params& p, const NormalState& s, double m_eff) {
    if (!s.unloading) return 0.0;
    return std::max(s.ax - s.af / (p.k2n * m_eff), 0.0);
  }

  // Stiffest slope is k(2a); velocity Verlet needs omega dt < 2 with omega^2 = k2/m_eff, and
  // omega^2 <= contacts k2/m_eff for a grain with up to `contacts` contacts (README, "Stability").
  static double critical_time_step(const Params& p, bool tangential, double contacts = 1) {
    double k = p.k2n;
    if (tangential) k = std::max(k, p.k2t);
    return 2.0 / std::sqrt(contacts * k);
  }
};
using Walton = WaltonT<>;

}  // namespace dem
