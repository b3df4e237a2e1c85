// The paper's energy-controlled force, Sec. V, Eqs. (25)-(30), calibrated by Eq. (28), in two
// readings of "the energy brought" (the reference energy of Eq. 27).
//
// Loading and every reloading along slope k(1) (Fig. 2, right). When an unloading starts at
// (xi, phi), the path down is a line (2a) to the knee xi_x, then the final elastic line (2b)
// phi = k(2b) xi, k(2b) = alpha k(1) (Eq. 29). Down to the origin it gives back the area
//   A(xi_x) = (phi xi + xi_x (k2b xi - phi)) / 2,
// linear in the knee: phi xi / 2 (chord to the origin, knee at 0) .. k2b xi^2 / 2 (knee at xi,
// a drop to 2b). The knee that gives back a target T (Eqs. 26-27 with T = e^2 E) is
//   xi_x = (phi xi - 2 T) / (phi - k2b xi),   k2a = (phi - k2b xi_x) / (xi - xi_x).
//
// The reference of T, chosen at the start of each unloading (the Reference policy):
//  - printed (Pournin, "pournin"): T = e^2 E, E the net energy of Eq. (25) since the contact
//    opened. A contact then dissipates (1 - e^2) E(start of its last unloading), not 1 - e^2 of
//    the gross work W of its loading phases that Sec. VI promises (README, item 8).
//  - gross (PourninGross, "pournin_gross"): T = e^2 W - R, W the work of all loading and
//    reloading phases, R what the contact already gave back. An unloading that reaches the
//    origin then ends with R = e^2 W: E_d/W = 1 - e^2 at the end of every contact whose last
//    unloading was admissible, whatever happened before (earlier clamps included: R carries
//    them). It is the only target that does so for every history, since an unloading cannot
//    know whether it is the last. A single loading/unloading has R = 0, W = E: both readings
//    are the same law there (and whenever R = 0, and for e = 1).
//    Admissibility (docs/pournin_gross.md): G = T - phi xi / 2 is <= 0 at all times (it
//    decreases on loading, since phi <= k1 xi; rises along 2a to exactly 0 at the knee of an
//    admissible plan; is constant on 2b and on the chord), so the gross knee is never below 0.
//    It lies beyond xi when T < k2b xi^2 / 2, typically a short reload from 2b (a reload by
//    d from (x_P, k2b x_P) right after an admissible unloading needs d > 2 (1 - e^2) alpha x_P /
//    (e^2 - alpha)); then the contact drops to 2b and gives back k2b xi^2 / 2 > T, the least
//    any path above 2b can. R keeps the excess, so a later larger unloading aims lower. Each
//    reload from x_s raises the excess by at most (1 - e^2)^2 alpha^2 k1 x_s^2 / (2 (e^2 -
//    alpha)), so at the end of a contact 0 <= (1 - e^2) - E_d/W <= (sum of those) / W: never
//    more than 1 - e^2 dissipated, short of it by O(alpha^2) only through drops.
//    Tangentially, a spring cut by sliding restarts as a fresh one (W = E, R = 0).
//
// Bound on alpha (README, "The bound on alpha"): for a single loading E = k1 xi^2/2 and
// xi_x = xi (1 - e^2)/(1 - alpha), inside [0, xi] only if alpha <= e^2. Above it, Eqs.
// (26)-(27) give back more than was brought. The paper prints 0 < alpha <= 1 - e^2 (Eq. 30);
// we enforce 0 < alpha <= e^2 (both readings: single contacts are the same).
//
// When the knee leaves [0, xi] (both readings):
//   xi_x < 0  (T > phi xi / 2, more to give back than the chord to the origin holds):
//             unload along the chord to the origin, which gives back phi xi / 2 < T;
//   xi_x > xi (T < k2b xi^2 / 2): drop at once to 2b and follow it, which gives back
//             k2b xi^2 / 2 <= E (the path never goes below 2b, so E >= k2b xi^2 / 2).
// Neither returns more than was brought: E - k2b xi^2/2 is non-decreasing on loading, constant
// on 2b, and falls along 2a to E(start) - A >= 0, since A <= E for both targets (e^2 E <= E;
// e^2 W - R <= W - R = E). They are counted in State::clamped_chord, _drop.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <type_traits>

#include "common.hpp"
#include "piecewise.hpp"
#include "scalar_tangential.hpp"

namespace dem {

// The path's energies at one point: E of Eq. (25), the gross work W of the loading phases and
// the work R given back (E = W - R).
struct PathEnergies {
  double E = 0, W = 0, R = 0;
};
// The reference energy of Eq. (27): what an unloading starting with energies q aims to give back.
struct PrintedReference {
  static constexpr const char* model_name = "pournin";
  static constexpr bool reads_gross = false;  // T needs E alone
  static double target(const PathEnergies& q, double e2) { return e2 * q.E; }
};
struct GrossReference {
  static constexpr const char* model_name = "pournin_gross";
  static constexpr bool reads_gross = true;  // T needs W and R
  static double target(const PathEnergies& q, double e2) { return e2 * q.W - q.R; }
};

// Bookkeeping (the energy ledger, reversal and clamp counts, E, W and R after every step) is
// kept only when asked for. Without it the state holds E, W and R at the start of the current
// branch only: along a branch they change by the branch's exact integral (a loading branch
// only adds to W, an unloading one only to R), which is taken once, when the next branch
// starts. Same path up to round-off, no work integral per step, a smaller state. The lean state
// of the printed reading holds no W and R at all: its target reads E alone and nothing shows
// them without bookkeeping (32 bytes less per pair slot, normal and tangential).
template <class Reference, bool Bookkeeping = true>
struct PourninPath {
  static constexpr bool keeps_gross = Bookkeeping || Reference::reads_gross;
  struct Coeffs {
    double k1, k2b, e2;  // loading slope, final elastic slope (N/m), restitution squared
    double k2a_max = std::numeric_limits<double>::infinity();  // the 2a slope's cap (N/m), below
  };
  struct Core {
    double xi = 0;           // last overlap of the path
    double E = 0;            // Eq. (25): now (bookkeeping) or at the start of the branch (lean)
    double xr = 0, fr = 0;   // start of the current branch
    double xx = 0, k2a = 0;  // knee and 2a slope of the current unloading
    bool unloading = false;
    Branch branch = Branch::loading;
  };
  struct Gross : Core {
    double W = 0, R = 0;  // gross work of the loading phases, work given back (E = W - R)
  };
  using Path = std::conditional_t<keeps_gross, Gross, Core>;
  struct Book : Path {
    double phi = 0;  // last force of the path (the lean state recomputes it: force_at(xi))
    int reversals = 0;
    int clamped_chord = 0, clamped_drop = 0;  // unloadings whose knee left [0, xi]
    int capped = 0;                           // unloadings whose 2a slope was capped
    Ledger ledger;
  };
  using State = std::conditional_t<Bookkeeping, Book, Path>;

  // The force at the path's last point.
  static double last_force(const Coeffs& c, const State& s) {
    if constexpr (Bookkeeping) return s.phi; else return force_at(c, s, s.xi);
  }
  // E, W, R at the path's last point (W and R NaN where the state does not keep them).
  static PathEnergies energies(const Coeffs& c, const State& s) {
    if constexpr (Bookkeeping) {
      return {s.E, s.W, s.R};
    } else {
      const double w = work_along(c, s, s.xr, s.xi);  // along the open branch
      if constexpr (keeps_gross) {
        return {s.E + w, s.unloading ? s.W : s.W + w, s.unloading ? s.R - w : s.R};
      } else {
        constexpr double none = std::numeric_limits<double>::quiet_NaN();
        return {s.E + w, none, none};
      }
    }
  }

  struct Unloading {
    double fr, k2a, xx;
    int chord, drop, capped = 0;
  };

  // Eqs. (26)-(27) from the point (xi, phi), aiming to give back T. A knee within round-off of
  // xi (alpha = e^2 puts it there exactly) is taken as a drop to 2b, one within round-off of 0
  // as the chord, so the 2a slope stays finite.
  // The cap (README, "The paper's k(2a)"): the 2a slope grows without bound as the knee nears
  // xi, and a slope the time step cannot follow would make the contact unstable. Above
  // c.k2a_max the line keeps its start (xi, phi) and takes the capped slope down to 2b: its knee
  // (k_max xi - phi)/(k_max - k2b) lies lower, so the unloading gives back more than T (less
  // is dissipated; the gross reading's R carries the excess like a drop's). That area must not
  // exceed E, what the contact holds now; where it would, the contact drops to 2b instead,
  // which gives back k2b xi^2 / 2 <= E and asks no stiffness of the step (a jump). With one cap
  // along a contact this happens only at round-off (the capped line, at least as steep as
  // k(1) and as every earlier capped 2a, lies on or below the path already taken; at the floor
  // k(1) it retraces a reload exactly): the test keeps E >= 0 exactly rather than to -1e-15. The scenes set the cap from their step
  // (src/integrator.hpp, cap_unloading_slope); at their allowed steps it lies 36x above the
  // single contact's slope, and no run of ours at an allowed step has reached it.
  static Unloading plan(const Coeffs& c, double xi, double phi, double T,
                        double E = std::numeric_limits<double>::infinity()) {
    if (xi <= 0.0) return {0.0, c.k2b, 0.0, 0, 0};
    const double den = phi - c.k2b * xi;  // >= 0: the path never goes below 2b
    const double num = phi * xi - 2.0 * T;
    const double xx = den > 0.0 ? num / den : xi;
    const double eps = 1e-12 * xi;
    if (xx >= xi - eps) return {c.k2b * xi, c.k2b, xi, 0, xx > xi + eps ? 1 : 0};  // drop to 2b
    if (xx <= eps) return {phi, phi / xi, 0.0, xx < -eps ? 1 : 0, 0};            // chord to 0
    const double k2a = (phi - c.k2b * xx) / (xi - xx);
    // Never below k1: a step that cannot follow the loading slope is beyond any cap's help.
    if (const double cap = std::max(c.k2a_max, c.k1); k2a > cap) {
      const double xc = std::max((cap * xi - phi) / (cap - c.k2b), 0.0);  // 0: the chord
      if (0.5 * (phi * xi + xc * (c.k2b * xi - phi)) > E) return {c.k2b * xi, c.k2b, xi, 0, 0, 1};
      if (xc <= eps) return {phi, phi / xi, 0.0, 0, 0, 1};  // even the chord is steeper than the cap
      return {phi, cap, xc, 0, 0, 1};
    }
    return {phi, k2a, xx, 0, 0};
  }

  // Both lines, then a select: in a settled bed about half the contacts unload at any time, in
  // no pattern a branch predictor can learn, so a jump here would be mispredicted half the time.
  DEM_HOT static double force_at(const Coeffs& c, const State& s, double x) {
    const double loading = s.fr + c.k1 * (x - s.xr);
    const double unloading = std::max(s.fr + s.k2a * (x - s.xr), c.k2b * x);  // 2a, then 2b below the knee
    return s.unloading ? unloading : loading;
  }

  // Energy the unloading described by s gives back from x down to the origin.
  static double area_to_origin(const Coeffs& c, const State& s, double x) {
    return integrate_linear_pieces([&](double q) { return force_at(c, s, q); }, 0.0, x,
                                   std::array<double, 1>{s.xx});
  }

  // E, W, R now; the lean state also folds its finished branch into them, so the caller must
  // start the next branch at xi right after.
  static PathEnergies close_branch(const Coeffs& c, State& s) {
    const PathEnergies q = energies(c, s);
    if constexpr (!Bookkeeping) {
      s.E = q.E;
      if constexpr (keeps_gross) {
        s.W = q.W;
        s.R = q.R;
      }
    }
    return q;
  }

  static void begin_unloading(const Coeffs& c, State& s) {
    const double phi = last_force(c, s);
    const PathEnergies q = close_branch(c, s);
    const Unloading u = plan(c, s.xi, phi, Reference::target(q, c.e2), q.E);
    s.unloading = true;
    s.xr = s.xi;
    s.fr = u.fr;
    s.k2a = u.k2a;
    s.xx = u.xx;
    if constexpr (Bookkeeping) {
      s.clamped_chord += u.chord;
      s.clamped_drop += u.drop;
      s.capped += u.capped;
    }
  }

  static double stored(const Coeffs& c, const State& s) requires Bookkeeping {
    if (s.unloading) return area_to_origin(c, s, s.xi);
    State t = s;
    begin_unloading(c, t);
    return area_to_origin(c, t, t.xi);
  }

  // Work of the force along the current branch from a to b: linear while loading, with one
  // kink at the knee while unloading (2a above it, 2b below). The trapezoids of
  // integrate_linear_pieces, written out: this runs once per contact and step.
  DEM_HOT static double work_along(const Coeffs& c, const State& s, double a, double b) {
    if (a == b) return 0.0;
    const double fa = force_at(c, s, a), fb = force_at(c, s, b);
    if (s.unloading && s.xx > std::min(a, b) && s.xx < std::max(a, b)) {
      const double fk = force_at(c, s, s.xx);
      return 0.5 * (fa + fk) * (s.xx - a) + 0.5 * (fk + fb) * (b - s.xx);
    }
    return 0.5 * (fa + fb) * (b - a);
  }

  // A reversal: the branch ends at s.xi and the next starts there. Out of the slot loop's way:
  // GCC inlined it there, by our reading of the binary's symbols, once it was small enough
  // (0.96 on the 20k bed).
  [[gnu::cold, gnu::noinline]] static void turn(const Coeffs& c, State& s, bool down) {
    if constexpr (Bookkeeping) ++s.reversals;
    if (down) {
      begin_unloading(c, s);
    } else {  // reloading at slope k(1) from where we are
      const double phi = last_force(c, s);
      close_branch(c, s);
      s.unloading = false;
      s.xr = s.xi;
      s.fr = phi;
    }
  }

  DEM_HOT static double advance(const Coeffs& c, State& s, double x) {
    const bool up = x > s.xi, down = x < s.xi;
    // A reversal is rare (about 3 % of the calls on the benchmark bed): one well-predicted test
    // (a select, then a jump), rather than two on the unpredictable s.unloading.
    if (s.unloading ? up : down) [[unlikely]] turn(c, s, down);
    double phi;
    if constexpr (Bookkeeping) {
      const double dw = work_along(c, s, s.xi, x);
      s.E += dw;
      if (up) s.W += dw; else s.R -= dw;
      s.xi = x;
      s.phi = phi = force_at(c, s, x);
      s.ledger.add(dw, up);
      s.ledger.stored = stored(c, s);
    } else {
      s.xi = x;
      phi = force_at(c, s, x);
    }
    const Branch down_branch = x > s.xx ? Branch::unloading : Branch::final_elastic;
    const Branch up_branch = ((s.xr == 0.0) & (s.fr == 0.0)) ? Branch::loading : Branch::reloading;
    s.branch = s.unloading ? down_branch : up_branch;
    return phi;
  }

  static void restart_at(const Coeffs& c, State& s, double x) {
    s.xi = x;
    if constexpr (Bookkeeping) {
      s.phi = c.k1 * x;
      s.E = 0.5 * c.k1 * x * x;
    } else {
      s.E = 0.0;  // at the start of the branch, the origin
    }
    if constexpr (keeps_gross) { s.W = s.E; s.R = 0.0; }  // nothing given back yet
    s.xr = s.fr = s.xx = s.k2a = 0.0;
    s.unloading = false;
    s.branch = x > 0 ? Branch::loading : Branch::none;
    if constexpr (Bookkeeping) s.ledger.stored = stored(c, s);
  }
};

// The law as the paper prints it (Eq. 27 with e^2 E).
using PourninLaw = PourninPath<PrintedReference>;
using PourninGrossLaw = PourninPath<GrossReference>;

// The model in either reading; Pournin and PourninGross below. Same calibration, bound, time
// step and output; only the knee of each unloading differs.
// Eq. (28) per unit effective mass, t(1) = t_c / 2; the same for both readings.
struct PourninParams {
  double k1n = 0, k1t = 0;  // Eq. (28) per unit effective mass, t(1) = t_c / 2
  double alpha = 0, alpha_t = 0, e2n = 0, e2t = 0, mu = 0;
  double k2a_cap = std::numeric_limits<double>::infinity();  // largest 2a slope / k1 (scenes set it)

  static PourninParams calibrate(const ContactSpec& s, bool tangential = true) {
    validate_common(s, tangential);
    PourninParams p;
    p.alpha = s.alpha;
    p.alpha_t = std::isnan(s.alpha_t) ? s.alpha : s.alpha_t;
    p.e2n = s.e_n * s.e_n;
    p.e2t = s.e_t * s.e_t;
    require(p.alpha > 0 && p.alpha <= p.e2n, "--alpha", p.alpha,
            "0 < alpha <= e_n^2 = " + fmt(p.e2n) +
                " (the paper's Eq. 30 prints 1 - e_n^2; see README)");
    if (tangential)
      require(p.alpha_t > 0 && p.alpha_t <= p.e2t, "--alpha-t", p.alpha_t,
              "0 < alpha_t <= e_t^2 = " + fmt(p.e2t) + " (alpha_t defaults to --alpha)");
    const double t1 = 0.5 * s.t_c, w = pi / (2.0 * t1);
    p.k1n = p.k1t = w * w;
    p.mu = s.mu;
    return p;
  }
};

template <class Reference, bool Bookkeeping = true>
struct PourninModel {
  using Law = PourninPath<Reference, Bookkeeping>;
  static constexpr const char* name = Reference::model_name;
  static constexpr bool needs_rate = false;
  static constexpr bool hysteretic = true;
  static constexpr bool bookkeeping = Bookkeeping;
  template <bool B> using variant = PourninModel<Reference, B>;
  using Params = PourninParams;

  using NormalState = typename Law::State;
  using TangentialState = typename Law::State;

  static typename Law::Coeffs normal_coeffs(const Params& p, double m_eff) {
    return {p.k1n * m_eff, p.alpha * p.k1n * m_eff, p.e2n, p.k2a_cap * p.k1n * m_eff};
  }

  DEM_HOT static double normal_force(const Params& p, NormalState& s, const NormalGeometry& g) {
    return Law::advance(normal_coeffs(p, g.m_eff), s, g.overlap);
  }

  DEM_HOT static Vec3 tangential_force(const Params& p, TangentialState& s, TangentialGeometry& g,
                               double normal_force) {
    return ScalarTangential<Law>::force({p.k1t * g.m_t, p.alpha_t * p.k1t * g.m_t, p.e2t, p.k2a_cap * p.k1t * g.m_t},
                                               s, g, coulomb_limit(p.mu, normal_force));
  }

  // Per-contact output (ParaView): branch, the knee of Eq. (27), and with bookkeeping the
  // paper's E (Eq. 25), the gross work W of the loading phases and the work R given back
  // (E = W - R).
  template <class Out> static void output(const NormalState& s, Out&& out) {
    out("branch", static_cast<int>(s.branch), true);
    if constexpr (Bookkeeping) out("reversals", s.reversals, true);
    if constexpr (Bookkeeping) {
      out("energy_E", s.E, false);
      out("gross_work_W", s.W, false);
      out("given_back_R", s.R, false);
    }
    out("knee_overlap", s.unloading ? s.xx : 0.0, false);
    if constexpr (Bookkeeping) out("clamped_unloadings", s.clamped_chord + s.clamped_drop, true);
    if constexpr (Bookkeeping) out("capped_unloadings", s.capped, true);
  }
  template <class Out> static void output_tangential(const TangentialState& s, Out&& out) {
    out("tangential_branch", static_cast<int>(s.branch), true);
  }

  static double release_overlap(const Params&, const NormalState&, double) { return 0.0; }

  // Single-contact 2a slope: k2a/k1 = (1 - 2 alpha + alpha e^2)/(e^2 - alpha) (from Eqs. 26-27
  // with E = k1 xi^2/2); infinite at alpha = e^2, where 2a is a vertical drop (1 returned: the
  // drop takes no time). omega^2 = k/m_eff.
  static double single_contact_k2a_ratio(double alpha, double e2) {
    return alpha < e2 ? (1.0 - 2.0 * alpha + alpha * e2) / (e2 - alpha) : 1.0;
  }
  // Duration of a single normal contact. Eq. (28) fixes only the loading time t(1) = t_c/2;
  // the unloading (2a, then 2b) takes another t_a + t_b, so a contact does not last t_c
  // (README, "The paper's model: duration"). In units of 1/omega1, omega1 = sqrt(k1/m_eff):
  //   t_a = acos(alpha (1-e^2)/(1-alpha)) / sqrt(b),  b = k2a/k1 (single contact)
  //   t_b = atan(sqrt(alpha) r / sqrt(e^2 - alpha r^2)) / sqrt(alpha),  r = xi_x/xi_max
  static double single_contact_duration(const Params& p) {
    const double w1 = std::sqrt(p.k1n), a = p.alpha, e2 = p.e2n;
    const double r = a < e2 ? (1.0 - e2) / (1.0 - a) : 1.0;
    const double ta = a < e2 ? std::acos(a * (1.0 - e2) / (1.0 - a)) /
                                   std::sqrt(single_contact_k2a_ratio(a, e2)) : 0.0;
    const double tb = std::atan(std::sqrt(a) * r / std::sqrt(e2 - a * r * r)) / std::sqrt(a);
    return (0.5 * pi + ta + tb) / w1;
  }

  // The slope the time step must resolve, over k(1): the single-contact 2a slope. At alpha = e^2,
  // 2a is a vertical drop, which limits no stability; but the reversal is sampled, and when the
  // law turns the grains still carry up to (omega_1 dt)^2 of the energy brought, which 2b then
  // hands back in full where e^2 of it was due: e_n^2 comes out up to (1 - e^2)(omega_1 dt)^2
  // high (208 % on e_n = 0.1 at omega_1 dt = 0.3; tests/test_collision.cpp). Keeping that within
  // 2 % of e^2 (1 % on e_n) at omega dt = 0.3 takes the ratio 0.3^2 (1 - e^2)/(0.02 e^2).
  static double resolved_k2a_ratio(double alpha, double e2) {
    if (alpha < e2) return single_contact_k2a_ratio(alpha, e2);
    return std::max(1.0, 4.5 * (1.0 - e2) / e2);
  }

  // The normal slope a contact is on now over the one critical_time_step assumes: above 1 on a
  // 2a line steeper than the single contact's (a knee near xi; scenes weigh their time-step
  // bound by it, Simulator::scene_bound).
  static double stiffness_excess(const Params& p, const NormalState& s, double m_eff) {
    if (!s.unloading || s.branch != Branch::unloading || !(m_eff > 0)) return 1.0;
    return s.k2a / (p.k1n * m_eff * std::max(1.0, resolved_k2a_ratio(p.alpha, p.e2n)));
  }

  // `contacts`: a grain's largest number of simultaneous contacts (README, "Stability").
  static double critical_time_step(const Params& p, bool tangential, double contacts = 1) {
    double k = p.k1n * std::max(1.0, resolved_k2a_ratio(p.alpha, p.e2n));
    if (tangential) k = std::max(k, p.k1t * std::max(1.0, resolved_k2a_ratio(p.alpha_t, p.e2t)));
    return 2.0 / std::sqrt(contacts * k);
  }
};

using Pournin = PourninModel<PrintedReference>;
using PourninGross = PourninModel<GrossReference>;

}  // namespace dem
