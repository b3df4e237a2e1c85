// The paper's model in its gross reading (PourninGross, models/pournin.hpp, docs/pournin_gross.md):
// every unloading aims at e^2 W - R. What it promises, checked here:
//  - on a single loading/unloading it is the printed model (bitwise);
//  - it never creates energy; at the end of every contact E_d/W = 1 - e^2 exactly when no
//    unloading was clamped, and 0 <= (1 - e^2) - E_d/W <= sum over reloads of B/W otherwise
//    (B below); the chord clamp never happens;
//  - a bead resting on a plane settles, on 2b at mg/(alpha k1), and its t_e converges with dt
//    to the exact (event-driven) t_e;
//  - in the dense column at small alpha every contact holds E_d/W within the bound.
#define BOOST_TEST_MODULE gross
#include <boost/test/unit_test.hpp>

#include <cmath>
#include <iostream>
#include <random>
#include <vector>

#include "cases/bead_on_plane/bead_on_plane.hpp"
#include "cases/collision/collision.hpp"
#include "cases/column/column.hpp"
#include "models/pournin.hpp"

using namespace dem;

namespace {

// Bound on how much one reload can raise Q = R + k2b xi^2/2 - e^2 W (docs/pournin_gross.md):
// from (x_s, phi_s >= k2b x_s) by d at slope k1, dQ = (k2b x - e^2 phi) dx, so
//   Q rises by at most max_{u <= d} [(1 - e^2) k2b x_s u - (e^2 k1 - k2b) u^2 / 2]
//   = (1 - e^2)^2 k2b^2 x_s^2 / (2 (e^2 k1 - k2b))   for d beyond the maximiser.
double reload_bound(const PourninGrossLaw::Coeffs& c, double xs, double d) {
  const double a = (1 - c.e2) * c.k2b * xs, b = c.e2 * c.k1 - c.k2b;
  const double u = b > 0 ? std::min(d, a / b) : d;
  return a * u - 0.5 * b * u * u;
}

// One contact: from zero overlap through `runs` monotone runs to random levels, back to zero.
std::vector<double> random_contact(std::mt19937& rng, double xi_max, int runs) {
  std::uniform_real_distribution<double> level(0.0, xi_max), frac(0.002, 0.08), coin(0.0, 1.0);
  std::vector<double> xs{0.0};
  double x = 0.0;
  for (int r = 0; r <= runs; ++r) {
    // Small moves around the current level now and then: the short reloads that clamp.
    const double target = r == runs ? 0.0
                          : coin(rng) < 0.3 ? std::clamp(x + (coin(rng) - 0.5) * 0.1 * xi_max, 1e-3 * xi_max, xi_max)
                                            : level(rng);
    const double h = frac(rng) * xi_max;
    while (std::abs(target - x) > 1e-15) {
      x = target > x ? std::min(target, x + h) : std::max(target, x - h);
      xs.push_back(x);
    }
  }
  return xs;
}

}  // namespace

// --- single contacts: both readings are one law -------------------------------------------

// A single loading and unloading has R = 0 and W = E (the same sums in the same order), so
// e^2 W - R = e^2 E to the last bit: every state along the path is identical.
BOOST_AUTO_TEST_CASE(single_loading_unloading_is_the_printed_law) {
  for (double e : {0.2, 0.5, 0.9, 1.0})
    for (double a_frac : {0.05, 0.5, 1.0}) {
      const double e2 = e * e;
      const PourninLaw::Coeffs c{1e5, a_frac * e2 * 1e5, e2};
      PourninLaw::State p{};
      PourninGrossLaw::State g{};
      for (int k = 1; k <= 300; ++k) {
        const double x = 1e-6 * (k <= 100 ? k : std::max(200 - k, 0));  // up, down, rest at 0
        PourninLaw::advance(c, p, x);
        PourninGrossLaw::advance({c.k1, c.k2b, c.e2}, g, x);
        BOOST_REQUIRE_EQUAL(p.phi, g.phi);
        BOOST_REQUIRE_EQUAL(p.ledger.work_returned, g.ledger.work_returned);
        BOOST_REQUIRE_EQUAL(p.ledger.stored, g.ledger.stored);
        BOOST_REQUIRE_EQUAL(p.xx, g.xx);
      }
      BOOST_CHECK_SMALL(g.ledger.dissipated() - (1 - e2) * g.W, 1e-12 * g.W);
    }
}

// Through the engine: a head-on collision, a sticky oblique wall impact (tangential spring with
// e_t = e_n, alpha_t = alpha, and with its own e_t, alpha_t) and a sliding one give the same
// numbers with both readings, and so does the column at l_i = 5e-4 m, where every contact is
// single.
BOOST_AUTO_TEST_CASE(single_contacts_through_the_engine_are_identical) {
  const double inf = std::numeric_limits<double>::infinity();
  for (auto [wall, angle, mu, e_t, alpha_t] : {std::tuple{false, 0.0, 0.5, 0.9, 0.5}, std::tuple{true, 35.0, inf, 0.9, 0.5},
                                               std::tuple{true, 35.0, inf, 0.7, 0.4}, std::tuple{true, 80.0, 0.1, 0.7, 0.4}}) {
    collision::Config c;
    c.spec = ContactSpec{0.9, e_t, 1e-4, mu, 0.5, alpha_t};
    c.wall = wall;
    c.angle_deg = angle;
    const auto p = collision::run<Pournin>(c), g = collision::run<PourninGross>(c);
    BOOST_TEST_INFO("wall " << wall << ", angle " << angle << ", mu " << mu << ", e_t " << e_t);
    BOOST_CHECK_EQUAL(p.e_n, g.e_n);
    BOOST_CHECK_EQUAL(p.e_t, g.e_t);
    BOOST_CHECK_EQUAL(p.t_c, g.t_c);
    BOOST_CHECK_EQUAL(p.slid, g.slid);
    BOOST_CHECK_EQUAL(p.tangential.work_returned, g.tangential.work_returned);
  }
  column::Config c;
  c.gap = 5e-4;
  const auto p = column::run<Pournin>(c), g = column::run<PourninGross>(c);
  BOOST_CHECK_EQUAL(p.epsilon, g.epsilon);
  for (std::size_t k = 0; k < p.contacts.size(); ++k) {
    BOOST_CHECK_EQUAL(p.contacts[k].dissipated, g.contacts[k].dissipated);
    BOOST_CHECK_EQUAL(g.contacts[k].reversals, g.contacts[k].episodes);  // single contacts
  }
}

// --- randomised load paths ------------------------------------------------------------------

// 4000 random contacts over a grid of (e, alpha). Along every path: the path stays above 2b and
// E - k2b xi^2/2 >= 0 (so nothing is given back that was not brought: R <= W - k2b xi^2/2), the
// chord clamp never happens (T <= phi xi/2 always), and an unloading drops to 2b exactly when
// Q = R + k2b xi^2/2 - e^2 W > 0 at its start. At the end of every contact:
//   - no clamped unloading: E_d/W = 1 - e^2 to round-off. A knee within 1e-12 xi of xi is taken
//     as the drop (pournin.hpp), which gives back up to 0.5e-12 k1 xi^2 more per unloading, and
//     the sums carry a few hundred terms: tol = 1e-12 (1 + n_unloadings k1 xi_max^2 / W);
//   - otherwise 0 <= (1 - e^2) - E_d/W <= (sum over reloads of reload_bound) / W.
// The printed reading, fed the same paths, misses 1 - e^2 on most of them: the test fails with
// e^2 E as the target (tried).
BOOST_AUTO_TEST_CASE(random_contacts_create_no_energy_and_keep_the_gross_ratio) {
  std::mt19937 rng(2024);
  int contacts = 0, clamped_contacts = 0, drops = 0, printed_off = 0;
  double worst_exact = 0, worst_bound_use = 0, worst_deficit = 0;
  const double xi_max = 1e-4;
  for (double e : {0.3, 0.7, 0.9, 0.95})
    for (double a_frac : {0.02, 0.2, 0.5, 0.9, 1.0}) {
      const double e2 = e * e, k1 = 2e5;
      const PourninGrossLaw::Coeffs c{k1, a_frac * e2 * k1, e2};
      const double tolQ = 1e-12 * k1 * xi_max * xi_max;
      for (int trial = 0; trial < 200; ++trial) {
        const auto xs = random_contact(rng, xi_max, 2 + trial % 12);
        PourninGrossLaw::State s{};
        PourninLaw::State p{};
        double bound = 0, x_s = 0, top = 0;
        bool in_reload = false;
        int unloadings = 0;
        for (std::size_t k = 1; k < xs.size(); ++k) {
          const bool up = xs[k] > xs[k - 1], down = xs[k] < xs[k - 1];
          if (up && s.unloading) { in_reload = true; x_s = xs[k - 1]; }
          const bool starts_unloading = down && !s.unloading;
          if (starts_unloading && in_reload) {
            bound += reload_bound(c, x_s, xs[k - 1] - x_s);
            in_reload = false;
          }
          const int drops_before = s.clamped_drop;
          const double Q_before = s.R + 0.5 * c.k2b * s.xi * s.xi - e2 * s.W;
          PourninGrossLaw::advance(c, s, xs[k]);
          PourninLaw::advance({c.k1, c.k2b, c.e2}, p, xs[k]);
          top = std::max(top, xs[k]);
          const double scale = 1e-12 * (s.W + 1e-30);
          if (starts_unloading) {
            ++unloadings;
            if (s.clamped_drop > drops_before) BOOST_REQUIRE_GT(Q_before, -tolQ);
            else BOOST_REQUIRE_LE(Q_before, tolQ);
          }
          BOOST_REQUIRE_GE(s.phi, c.k2b * xs[k] - 1e-9 * c.k1 * xi_max);
          BOOST_REQUIRE_GE(s.E - 0.5 * c.k2b * xs[k] * xs[k], -scale);
          BOOST_REQUIRE_LE(s.R, s.W - 0.5 * c.k2b * xs[k] * xs[k] + scale);
          BOOST_REQUIRE_GE(s.ledger.dissipated(), -scale);
          BOOST_REQUIRE_GE(s.ledger.stored, -scale);
        }
        ++contacts;
        BOOST_REQUIRE_EQUAL(s.clamped_chord, 0);
        const double ratio = s.ledger.dissipated() / s.W, deficit = (1 - e2) - ratio;
        const double tol = 1e-12 * (1 + unloadings * k1 * top * top / s.W);
        BOOST_TEST_INFO("e " << e << ", alpha " << c.k2b / k1 << ", trial " << trial);
        if (s.clamped_drop == 0) {
          BOOST_REQUIRE_SMALL(deficit, tol);
          worst_exact = std::max(worst_exact, std::abs(deficit));
        } else {
          ++clamped_contacts;
          drops += s.clamped_drop;
          BOOST_REQUIRE_GE(deficit, -tol);
          BOOST_REQUIRE_LE(deficit, bound / s.W + tol);
          worst_deficit = std::max(worst_deficit, deficit / (1 - e2));
          worst_bound_use = std::max(worst_bound_use, deficit / (bound / s.W));
        }
        if (std::abs(p.ledger.dissipated() / p.W - (1 - e2)) > 1e-6) ++printed_off;
      }
    }
  std::cout << "gross reading, " << contacts << " random contacts: " << clamped_contacts
            << " with a clamped unloading (" << drops << " drops to 2b, no chord); worst |E_d/W - (1 - e^2)| "
            << "without clamp " << worst_exact << "; with clamps at most " << worst_deficit
            << " of 1 - e^2 below, at most " << worst_bound_use << " of the bound; the printed reading misses "
            << "1 - e^2 on " << printed_off << "\n";
  BOOST_CHECK_GT(clamped_contacts, contacts / 20);  // both branches well exercised
  BOOST_CHECK_LT(clamped_contacts, contacts - contacts / 20);
  BOOST_CHECK_GT(printed_off, contacts / 2);
}

// --- the bead on a plane (Fig. 6) -----------------------------------------------------------

namespace {

// The bead of Fig. 6 solved exactly, event by event. Every branch of the law is a line
// phi = f0 + k (x - x0), so between events the overlap is harmonic about x_eq = x0 + (mg - f0)/k
// with omega^2 = k/m:  x - x_eq = A cos(p), v = -A omega sin(p), the phase p growing as omega t.
// Events: a reversal (v = 0), the knee of 2a, lift-off at x = 0. The law itself (PourninGrossLaw)
// is fed the exact event positions: it is rate-independent and its pieces are lines, so its
// plans, clamps and forces are exact. At a reversal the law plans its unloading first: after a
// drop the force may be below the weight, and the bead then goes down again at once (a reload).
// t_e is the last instant at which |phi/mg - 1| > tol: on a branch, phi - mg = k A cos(p),
// violated while |cos p| > r = tol mg/(k A).
struct ExactBead {
  double m, g, tol;
  PourninGrossLaw::Coeffs c;
  double t_e = 0, x_end = 0;
  int events = 0, events_to_t_e = 0;  // reversals, knees and lift-offs (up to t_e)

  // Last time within [t0, t0 + (p1 - p0)/w] with |cos p| > r, p increasing from p0 to p1 (both
  // in [-pi, pi], p1 - p0 <= pi); keeps the latest in t_e.
  void violations(double t0, double w, double p0, double p1, double r) {
    if (r >= 1) return;
    double last = p0 - 1;
    if (std::abs(std::cos(p1)) > r) last = p1;
    else
      for (double q : {std::acos(r), std::acos(r) - pi})  // where |cos| falls through r
        if (q >= p0 && q <= p1) last = std::max(last, q);
    if (last >= p0 && t0 + (last - p0) / w >= t_e) {
      t_e = t0 + (last - p0) / w;
      events_to_t_e = events;
    }
  }

  double run(double T) {
    const double mg = m * g;
    PourninGrossLaw::State s{};
    double x = 0, v = 0, t = 0;
    t_e = 0;
    while (t < T && events < 200000) {
      ++events;
      bool down = v > 0;
      if (v == 0) {
        if (!s.unloading && s.phi > mg) {  // at a maximum: plan the unloading
          PourninGrossLaw::begin_unloading(c, s);
          s.phi = s.fr;  // after a drop to 2b, the force there
        }
        if (s.phi == mg) break;  // at rest with the weight carried: for ever
        down = s.phi < mg;
      }
      double f0, k, low = 0;
      if (down) { f0 = s.phi; k = c.k1; }
      else if (x > s.xx) { f0 = s.fr + s.k2a * (x - s.xr); k = s.k2a; low = s.xx; }
      else { f0 = c.k2b * x; k = c.k2b; }
      const double w = std::sqrt(k / m), x_eq = x + (mg - f0) / k;
      const double A = std::hypot(x - x_eq, v / w);
      if (A <= 1e-14 * x) break;  // at rest, the weight carried to round-off: for ever
      double p0 = std::atan2(-v / w, x - x_eq);
      double p1, x1;
      if (down) {  // to the maximum, p = 0
        if (p0 > 0) p0 -= 2 * pi;
        p1 = 0;
        x1 = x_eq + A;
      } else if (x_eq - A >= low) {  // to the minimum, p = pi
        if (p0 < 0) p0 += 2 * pi;
        p1 = pi;
        x1 = x_eq - A;
      } else {  // to the knee (on to 2b) or to x = 0 (lift-off)
        if (p0 < 0) p0 += 2 * pi;
        p1 = std::acos((low - x_eq) / A);
        x1 = low;
      }
      violations(t, w, p0, p1, tol * mg / (k * A));
      t += (p1 - p0) / w;
      v = -A * w * std::sin(p1);
      if (p1 == 0 || p1 == pi) v = 0;
      PourninGrossLaw::advance(c, s, x1);
      x = x1;
      if (x1 == 0 && !down) {  // lift-off: a free flight and a new contact
        t += 2 * -v / g;
        t_e = t;
        v = -v;
        s = PourninGrossLaw::State{};
      }
    }
    x_end = x;
    return t_e;
  }
};

ExactBead exact_bead(const bead_on_plane::Config& cfg) {
  const auto p = PourninGross::Params::calibrate(cfg.spec, false);
  return ExactBead{cfg.mass, cfg.g, cfg.tolerance, PourninGross::normal_coeffs(p, cfg.mass)};
}

}  // namespace

// The bead settles for every alpha of the admissible range: the force is the weight within the
// 1e-3 of t_e for the last 10% of the run (500 t_c), and the bead rests on 2b, at
// x = mg/(alpha k1): once the reloads are short, every unloading drops to 2b (Q > 0), and each
// drop-and-reload from rest on 2b multiplies the distance to mg/k2b by (1 - 2 alpha), so the
// sequence converges to the point where 2b alone carries the weight (docs/pournin_gross.md).
// What is left at the end is the round-off of the overlap, computed from positions of order
// R = 0.018 m against x ~ 1e-8 .. 2.5e-7 m (observed: force and overlap within 3e-9 of the
// exact rest); we require 1e-6, a thousandth of the settling tolerance.
BOOST_AUTO_TEST_CASE(bead_settles_on_2b_for_every_alpha) {
  double worst = 0;
  for (double e : {0.9, 0.95})
    for (double a_frac : {0.05, 0.1, 0.25, 0.4, 0.55, 0.62, 0.75, 0.9, 1.0}) {
      bead_on_plane::Config cfg;
      cfg.spec.e_n = e;
      cfg.spec.alpha = a_frac * e * e;
      const auto r = bead_on_plane::run<PourninGross>(cfg);
      const auto p = PourninGross::Params::calibrate(cfg.spec, false);
      const double x_rest = cfg.mass * cfg.g / (cfg.spec.alpha * p.k1n * cfg.mass);
      BOOST_TEST_INFO("e " << e << ", alpha " << cfg.spec.alpha);
      BOOST_CHECK(r.settled);
      BOOST_CHECK_SMALL(r.final_force_over_weight - 1, 1e-6);
      BOOST_CHECK_LE(r.late_force_range, 1e-6);
      BOOST_CHECK_CLOSE_FRACTION(r.final_overlap, x_rest, 1e-6);
      BOOST_CHECK_SMALL(r.energy_balance_error, 1e-8);
      worst = std::max({worst, std::abs(r.final_force_over_weight - 1), r.late_force_range, std::abs(r.final_overlap / x_rest - 1)});
    }
  std::cout << "bead on a plane, 18 (e_n, alpha): settled, largest deviation from rest on 2b " << worst << "\n";
}

// At alpha = 1/2 the exact bead stops dead: each reload from rest on 2b turns at 2mg/k1, which is
// mg/k2b, so the first unloading that drops lands on the rest point itself, and nothing moves
// after it. (The simulation sees the last reversal up to a step late and keeps an O(dt)
// oscillation of about (pi dt/t_c) of the last reload's force swing, which at dt <= t_c/400 is
// still near the 1e-3 of t_e: this alpha is why t_e is tested at other values below.)
BOOST_AUTO_TEST_CASE(exact_bead_at_alpha_one_half_stops_at_its_last_drop) {
  bead_on_plane::Config cfg;  // e_n = 0.9, alpha = 0.5
  ExactBead ex = exact_bead(cfg);
  ex.run(cfg.duration);
  const auto p = PourninGross::Params::calibrate(cfg.spec, false);
  BOOST_CHECK_LT(ex.events, 20);
  BOOST_CHECK_CLOSE_FRACTION(ex.x_end, 2 * cfg.g / p.k1n, 1e-12);
}

// t_e of the simulation against the exact t_e. The simulated t_e is the last sample with a
// violation. Each reversal is seen at the first sample after it, up to a step late, and the
// motion after a late reversal (a drop, a new 2a) starts up to that step later: so
// |t_e(dt) - t_e| <= N dt, N the number of events of the exact solution up to t_e (observed:
// 0.05 .. 0.3 N dt), first order. We take the worst case over 16 step sizes per octave (each
// puts the reversals elsewhere within a step), check it against N dt and fit the order of that
// envelope. Two alphas on either side of 1/2, where the bead does not stop dead.
BOOST_AUTO_TEST_CASE(bead_t_e_converges_to_the_exact_t_e) {
  for (double alpha : {0.35, 0.7}) {
    bead_on_plane::Config cfg;
    cfg.spec.alpha = alpha;
    cfg.duration = 0.006;  // 60 t_c, more than t_e / 0.9 for both
    ExactBead ex = exact_bead(cfg);
    const double t_exact = ex.run(cfg.duration), t_c = cfg.spec.t_c;
    std::vector<double> lh, le;
    double use = 0;  // largest |t_e(dt) - t_e| / (N dt)
    std::cout << "bead alpha " << alpha << ": exact t_e " << t_exact << " s after " << ex.events_to_t_e
              << " events; worst |t_e(dt) - t_e| / dt at dt = t_c/100 .. t_c/800:";
    for (double h : {1.0 / 100, 1.0 / 200, 1.0 / 400, 1.0 / 800}) {
      double worst = 0;
      for (int j = 0; j < 16; ++j) {
        cfg.dt = h * (1 + j / 16.0) * t_c;
        const auto r = bead_on_plane::run<PourninGross>(cfg);
        BOOST_TEST_INFO("alpha " << alpha << ", dt = t_c * " << cfg.dt / t_c);
        BOOST_REQUIRE(r.settled);
        BOOST_CHECK_LE(std::abs(r.t_e - t_exact), ex.events_to_t_e * cfg.dt);
        worst = std::max(worst, std::abs(r.t_e - t_exact));
        use = std::max(use, std::abs(r.t_e - t_exact) / (ex.events_to_t_e * cfg.dt));
      }
      lh.push_back(std::log(h));
      le.push_back(std::log(worst));
      std::cout << " " << worst / (h * t_c);
    }
    const double order = (le.front() - le.back()) / (lh.front() - lh.back());
    std::cout << " (order " << order << "; at most " << use << " N dt)\n";
    BOOST_TEST_INFO("alpha " << alpha << ": observed order " << order);
    BOOST_CHECK(order > 0.7 && order < 1.4);
  }
}

// --- the dense column ------------------------------------------------------------------------

// Column at l_i = 0 (the paper's dense case), alpha = 0.05: every contact's E_d/W against the
// bound of the randomised test, 0 <= (1 - e^2) - E_d/W <= sum over its reloads of
// reload_bound / W, with each reload read off the law's state as the run goes (a reload starts
// at the state's xr and ends where the next unloading starts). Without clamps the bound
// collapses to round-off: 1e-12 as above. The bound scales as alpha^2 / (e^2 - alpha): at
// alpha = 0.05 it is small, and at the paper's alpha = 0.5 it is not (tested too, with the
// ratios it allows).
BOOST_AUTO_TEST_CASE(dense_column_keeps_the_gross_ratio_within_the_bound) {
  for (double alpha : {0.05, 0.5}) {
    column::Config cfg;
    cfg.spec.alpha = alpha;
    const auto p = PourninGross::Params::calibrate(cfg.spec, false);
    struct Track { bool reloading = false; double xs = 0, bound = 0; };
    std::vector<Track> track(cfg.beads);
    auto see = [&](const auto& c, int index) {
      Track& t = track[index - 1];
      const auto& s = c.normal;
      const PourninGrossLaw::Coeffs k = PourninGross::normal_coeffs(p, c.m_eff);
      if (s.branch == Branch::reloading && !t.reloading) { t.reloading = true; t.xs = s.xr; }
      if (s.unloading && t.reloading) {
        t.bound += reload_bound(k, t.xs, s.xr - t.xs);
        t.reloading = false;
      }
    };
    const auto r = column::run<PourninGross>(cfg, [&](const auto& sim) {
      for (const auto& c : sim.wall_contacts()) see(c, 1);
      for (const auto& c : sim.pair_contacts()) see(c, int(c.j) + 1);
    });
    const double e2 = p.e2n;
    int clamped = 0;
    double worst = 0, worst_bound = 0;
    for (const auto& c : r.contacts) {
      const double deficit = (1 - e2) - c.dissipated / c.work_in, b = track[c.index - 1].bound / c.work_in;
      BOOST_TEST_INFO("alpha " << alpha << ", contact " << c.index << ": E_d/W " << c.dissipated / c.work_in << ", bound " << b);
      BOOST_CHECK_GE(deficit, -1e-12);
      BOOST_CHECK_LE(deficit, b + 1e-12);
      if (c.clamped_drop == 0) BOOST_CHECK_SMALL(deficit, 1e-12);
      BOOST_CHECK_EQUAL(c.clamped_chord, 0);
      clamped += c.clamped_drop;
      worst = std::max(worst, deficit);
      worst_bound = std::max(worst_bound, b);
    }
    std::cout << "column l_i = 0, alpha " << alpha << ": epsilon " << r.epsilon << ", largest (1 - e^2) - E_d/W "
              << worst << ", largest bound " << worst_bound << ", drops " << clamped << "\n";
    if (alpha == 0.05) BOOST_CHECK_LE(worst_bound, 0.01 * (1 - e2));  // within 1% of 1 - e^2
  }
}

// --- the lean state (scenes without bookkeeping: deposition, benchmark) ---------------------

// Without bookkeeping the path keeps E, W, R at the start of its branch and folds the branch's
// exact integral in when the next one starts (models/pournin.hpp). It must be the same law:
// on random contacts (reloads, clamps, drops) and on random 3D tangential springs that slide
// and reverse, forces and branches agree with the bookkept path at every step, and E, W, R
// agree at the end, to round-off (1e-12 of the largest force or energy: the two sum the same
// trapezoids in a different grouping). A lean path that forgot to fold a branch (or folded
// one twice) misses by the branch's whole work, orders of magnitude above.
template <class Reference>
void lean_follows_book() {
  using Book = PourninPath<Reference, true>;
  using Lean = PourninPath<Reference, false>;
  const typename Book::Coeffs c{1e5, 0.3e5, 0.81};
  const typename Lean::Coeffs cl{c.k1, c.k2b, c.e2};
  std::mt19937 rng(7);
  const double xi_max = 1e-5, f_scale = c.k1 * xi_max, w_scale = 0.5 * c.k1 * xi_max * xi_max;
  int branches_seen = 0;
  for (int trial = 0; trial < 300; ++trial) {
    typename Book::State b;
    typename Lean::State l;
    for (double x : random_contact(rng, xi_max, 8)) {
      const double fb = Book::advance(c, b, x), fl = Lean::advance(cl, l, x);
      BOOST_REQUIRE_SMALL(fb - fl, 1e-12 * f_scale);
      BOOST_REQUIRE(b.branch == l.branch);
      branches_seen |= 1 << static_cast<int>(b.branch);
    }
    const PathEnergies q = Lean::energies(cl, l);
    BOOST_REQUIRE_SMALL(q.E - b.E, 1e-12 * w_scale * 8);
    if constexpr (Lean::keeps_gross) {
      BOOST_REQUIRE_SMALL(q.W - b.W, 1e-12 * w_scale * 8);
      BOOST_REQUIRE_SMALL(q.R - b.R, 1e-12 * w_scale * 8);
    } else {
      BOOST_REQUIRE(std::isnan(q.W) && std::isnan(q.R));  // not kept: the printed target reads E alone
    }
  }
  BOOST_CHECK_EQUAL(branches_seen & 0x1e, 0x1e);  // loading, 2a, 2b and reloading all visited
  // Tangential: the same law through ScalarTangential, with the Coulomb cut and reversals.
  std::uniform_real_distribution<double> step(-0.3, 1.0), side(-1.0, 1.0);
  int slides = 0;
  for (int trial = 0; trial < 100; ++trial) {
    typename Book::State b;
    typename Lean::State l;
    Vec3 xb = Vec3::Zero(), xl = Vec3::Zero();
    const Vec3 dir = Vec3(1, side(rng), side(rng)).normalized();
    for (int k = 0; k < 200; ++k) {
      const Vec3 inc = 0.05 * xi_max * (step(rng) * dir + 0.3 * Vec3(side(rng), side(rng), side(rng)));
      const double limit = 0.4 * f_scale * (1.0 + 0.5 * std::sin(0.1 * k));
      TangentialGeometry gb{xb + inc, inc, Vec3::Zero(), 1.0}, gl{xl + inc, inc, Vec3::Zero(), 1.0};
      const Vec3 fb = ScalarTangential<Book>::force(c, b, gb, limit);
      const Vec3 fl = ScalarTangential<Lean>::force(cl, l, gl, limit);
      BOOST_REQUIRE_SMALL((fb - fl).norm(), 1e-12 * f_scale);
      BOOST_REQUIRE_SMALL((gb.overlap - gl.overlap).norm(), 1e-12 * xi_max);
      BOOST_REQUIRE(b.branch == l.branch);
      slides += b.branch == Branch::sliding;
      xb = gb.overlap;
      xl = gl.overlap;
    }
  }
  BOOST_CHECK_GT(slides, 100);  // the cut was exercised
}

BOOST_AUTO_TEST_CASE(lean_state_follows_the_bookkept_path) {
  lean_follows_book<PrintedReference>();
  lean_follows_book<GrossReference>();
  // The printed reading's lean state carries no W and R (16 bytes per path), the gross one does.
  static_assert(!PourninPath<PrintedReference, false>::keeps_gross && PourninPath<GrossReference, false>::keeps_gross);
  BOOST_CHECK_EQUAL(sizeof(PourninPath<GrossReference, false>::State) - sizeof(PourninPath<PrintedReference, false>::State),
                    2 * sizeof(double));
}
