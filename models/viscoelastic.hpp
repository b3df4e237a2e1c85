// Viscoelastic (Cundall-Strack) force, Eqs. (10)-(11), calibrated by Eq. (22).
//
//   phi_n = k_n xi_n + c_n dxi_n/dt          phi_t = k_t xi_t + c_t dxi_t/dt
//
// Calibration (Eq. 22) makes a single sticky contact last t_c (until xi_n returns to zero)
// and restore e_n, e_t. Eq. (22) prints c_t = -m_t ln(e_t)/t_c; the tangential equation (21)
// has the same form as the normal one, so c_t = -2 m_t ln(e_t)/t_c: the printed value misses
// the factor 2 (README, "Where the paper is wrong"; tests/test_calibration.cpp).
// The force is kept as written, tensile in the last (2/pi) atan(|ln e_n|/pi) of the contact (the
// force (w^2 - g^2) sin wt + 2 g w cos wt vanishes at wt = pi - 2 atan(g/w)), because Eq. (22)
// relies on it; the Coulomb limit then allows no tangential force there.
#pragma once

#include <algorithm>
#include <cmath>
#include <type_traits>

#include "common.hpp"

namespace dem {

// Stiffness and damping per unit effective mass (k = kn m_eff, c = cn m_eff): one set of
// parameters serves every pair, whatever its masses (Sec. III, Eq. 22).
//
// Clamped tensile force (Tensile::clamp, LAMMPS's limit_damping): phi_n = max(k xi + c xi', 0).
// On xi = (v/w) e^(-g t) sin(w t) (g = c/2, w^2 = k - g^2 per unit mass) the force vanishes at
// w t_f = pi - 2 atan(r), r = g/w, where xi' = -v e^(-g t_f) exactly (cos(2 theta) + r sin(2
// theta) = 1, tan theta = r); the grains then fly apart force-free, so the clamped contact
// restitutes
//   e_clamp = exp(-r (pi - 2 atan r)) = e exp(2 r atan r)   (Eq. 22: r = -ln(e)/pi)
// 0.90203 for e = 0.9, 0.5449 for 0.5, and its force lasts t_f = t_c (1 - 2 atan(r)/pi).
// Tensile::clamp_calibrated solves r (pi - 2 atan r) = -ln e for r instead (increasing from 0
// to 2, so e > exp(-2) = 0.1353 is required: a clamped dashpot cannot restitute less) and sets
// w = (pi - 2 atan r)/t_c, g = r w: the clamped contact then restitutes e over a force lasting
// t_c. The tangential coefficients are unchanged (their half period is t_c).
struct ViscoelasticParams {
  double kn = 0, cn = 0, kt = 0, ct = 0, mu = 0;
  bool clamp = false;  // no tensile normal force

  // r with r (pi - 2 atan r) = L, 0 <= L < 2 (bisection: 60 halvings of [0, 1e8] reach round-off)
  static double clamped_ratio(double L) {
    double lo = 0, hi = 1e8;
    for (int k = 0; k < 200 && hi - lo > 1e-16 * hi; ++k) {
      const double r = 0.5 * (lo + hi);
      (r * (pi - 2.0 * std::atan(r)) < L ? lo : hi) = r;
    }
    return 0.5 * (lo + hi);
  }

  static ViscoelasticParams calibrate(const ContactSpec& s, bool tangential = true) {
    validate_common(s, tangential);
    const double ln_n = std::log(s.e_n), ln_t = std::log(s.e_t);
    ViscoelasticParams p;
    p.kn = (pi * pi + ln_n * ln_n) / (s.t_c * s.t_c);
    p.cn = -2.0 * ln_n / s.t_c;
    p.clamp = s.tensile != Tensile::keep;
    if (s.tensile == Tensile::clamp_calibrated) {
      require(s.e_n > std::exp(-2.0), "--e-n", s.e_n,
              "e_n > exp(-2) = 0.135335 with --tensile clamp-calibrated (a clamped dashpot restitutes at least that)");
      const double r = clamped_ratio(-ln_n), w = (pi - 2.0 * std::atan(r)) / s.t_c, g = r * w;
      p.kn = w * w + g * g;
      p.cn = 2.0 * g;
    }
    p.kt = (pi * pi + ln_t * ln_t) / (s.t_c * s.t_c);
    p.ct = -2.0 * ln_t / s.t_c;
    p.mu = s.mu;
    return p;
  }
};

// Bookkeeping: the energy ledger and the reversal count of each contact (on by default); a
// scene that does not report them takes Viscoelastic::variant<false>, whose force law is the
// same and whose per-contact state is empty.
template <bool Bookkeeping = true>
struct ViscoelasticT {
  static constexpr const char* name = "viscoelastic";
  static constexpr bool needs_rate = true;   // the dashpot needs dxi/dt
  static constexpr bool hysteretic = false;  // no branches
  static constexpr bool bookkeeping = Bookkeeping;
  template <bool B> using variant = ViscoelasticT<B>;

  using Params = ViscoelasticParams;

  struct NormalBook {
    double xi = 0, phi = 0;  // last sample, for the trapezoid of the ledger
    double rate = 0;         // last xi' (the clamped force's release overlap)
    bool fresh = true;       // not evaluated yet
    bool unloading = false;
    int reversals = 0;
    Ledger ledger;
  };
  struct TangentialBook {
    Vec3 phi = Vec3::Zero();
    bool fresh = true;
    Branch branch = Branch::none;  // sliding while on the Coulomb limit
    Ledger ledger;
  };
  struct TangentialLean {
    Branch branch = Branch::none;
  };
  using NormalState = std::conditional_t<Bookkeeping, NormalBook, NoState>;
  using TangentialState = std::conditional_t<Bookkeeping, TangentialBook, TangentialLean>;

  DEM_HOT static double normal_force(const Params& p, NormalState& s, const NormalGeometry& g) {
    const double k = p.kn * g.m_eff, c = p.cn * g.m_eff;
    double phi = mul_add(k, g.overlap, c * g.rate);
    if (p.clamp) phi = std::max(phi, 0.0);
    if constexpr (Bookkeeping) {
      s.rate = g.rate;
      if (s.fresh) s.phi = p.clamp ? std::max(c * g.rate, 0.0) : c * g.rate;  // first touch: the path starts at (0, c xi'), the dashpot's jump
      s.fresh = false;
      const bool up = g.overlap > s.xi, down = g.overlap < s.xi;
      if ((up && s.unloading) || (down && !s.unloading)) { s.unloading = down; ++s.reversals; }
      s.ledger.add(0.5 * (s.phi + phi) * (g.overlap - s.xi), up);
      s.xi = g.overlap;
      s.phi = phi;
      s.ledger.stored = 0.5 * k * g.overlap * g.overlap;
    }
    return phi;
  }

  // Coulomb (Eq. 8) by cutting the spring so that the force law, evaluated on the new spring,
  // gives exactly the capped force: the next step starts from a consistent state.
  DEM_HOT static Vec3 tangential_force(const Params& p, TangentialState& s, TangentialGeometry& g,
                               double normal_force) {
    const double k = p.kt * g.m_t, c = p.ct * g.m_t;
    const Vec3 old = g.overlap - g.increment;  // the ledger's: loading if the spring grows
    const bool loading = norm2(g.overlap) > norm2(old);
    Vec3 f = mul_add(k, g.overlap, c * g.rate);
    const double limit = coulomb_limit(p.mu, normal_force), f2 = norm2(f);
    const bool sliding = f2 > limit * limit;
    s.branch = sliding ? Branch::sliding : Branch::none;
    if (sliding) {
      f *= limit / std::sqrt(f2);
      g.overlap = mul_add(-c, g.rate, f) / k;
    }
    if constexpr (Bookkeeping) {
      if (s.fresh) s.phi = c * g.rate;  // first touch, as in the normal direction
      s.fresh = false;
      s.ledger.add(0.5 * (s.phi + f).dot(g.increment), loading);
      s.phi = f;
      s.ledger.stored = 0.5 * k * g.overlap.squaredNorm();
    }
    return f;
  }

  // Per-contact output (ParaView): nothing beyond the engine's fields for the normal law.
  template <class Out> static void output(const NormalState& s, Out&& out) {
    if constexpr (Bookkeeping) out("reversals", s.reversals, true);
  }
  template <class Out> static void output_tangential(const TangentialState& s, Out&& out) {
    out("tangential_branch", static_cast<int>(s.branch), true);
  }

  // Overlap at which the contact stops acting on the grains (Sec. III: when xi_n is back to 0).
  // Clamped: where k xi + c xi' = 0 on the way out, xi = -(c/k) xi' with the rate of the free
  // flight that follows (the last one seen; the lean variant keeps none and says 0).
  static double release_overlap(const Params& p, const NormalState& s, double) {
    if constexpr (Bookkeeping) {
      if (p.clamp && s.rate < 0) return -p.cn / p.kn * s.rate;
    }
    return 0.0;
  }

  // Linear stability limit of our velocity Verlet on the damped oscillator xi'' + c xi' + k xi = 0
  // (per unit mass). The dashpot sees the predicted rate v_n + dt a_n (Simulator::predict_rates),
  // not the half-step velocity of the classic central-difference scheme, whose limit
  // (2/omega)(sqrt(1 + z^2) - z) (z = c/(2 omega)) is 23 % too large here at e = 0.5, 56 % at
  // e = 0.1. The amplification matrix of (x, v, a) loses stability through the eigenvalue -1:
  // with x_n = -x_{n-1}, v_n = v_{n-1} forces v = 0, then x_n = x + dt^2 a/2 and a_n = -k x_n -
  // c dt a give k dt^2 + 4 c dt - 4 = 0, i.e.
  //   dt_crit = 2 (sqrt(k + c^2) - c) / k = (2/omega)(sqrt(1 + 4 z^2) - 2 z)
  // (checked against the measured onset of growth, tests/test_stability.cpp).
  // `contacts`: a grain's largest number of simultaneous contacts in the scene. The damping is
  // stiffness-proportional (c/k is the same for every contact, walls included), so the scene's
  // modes decouple with c_mode = (c/k) omega_mode^2, and omega_mode^2 <= contacts * k (README,
  // "Stability"): the limit is that of (contacts k, contacts c), which decreases with both.
  static double critical_time_step(const Params& p, bool tangential, double contacts = 1) {
    auto limit = [contacts](double k, double c) {
      k *= contacts;
      c *= contacts;
      return 2.0 * (std::sqrt(k + c * c) - c) / k;
    };
    double dt = limit(p.kn, p.cn);
    if (tangential) dt = std::min(dt, limit(p.kt, p.ct));
    return dt;
  }
};
using Viscoelastic = ViscoelasticT<>;

}  // namespace dem
