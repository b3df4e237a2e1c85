// Each force law alone, driven by prescribed overlap sequences (no engine, no integrator).
#define BOOST_TEST_MODULE laws
#include <boost/test/unit_test.hpp>

#include <random>
#include <vector>

#include "models/pournin.hpp"
#include "models/viscoelastic.hpp"
#include "models/walton.hpp"

using namespace dem;

namespace {

// Random loading / unloading / reloading sequences of a non-negative overlap: monotone runs
// towards random levels in [0, xi_max], in random step sizes, with a return to zero (a closed
// cycle) now and then.
std::vector<double> random_path(std::mt19937& rng, double xi_max, int runs) {
  std::uniform_real_distribution<double> level(0.0, xi_max), frac(0.002, 0.08), coin(0.0, 1.0);
  std::vector<double> xs{0.0};
  double x = 0.0;
  for (int r = 0; r < runs; ++r) {
    const double target = coin(rng) < 0.15 ? 0.0 : level(rng);
    const double h = frac(rng) * xi_max;
    while (std::abs(target - x) > 1e-15) {
      x = target > x ? std::min(target, x + h) : std::max(target, x - h);
      xs.push_back(x);
    }
  }
  xs.push_back(0.0);
  return xs;
}

// Independent work estimate: a twin law fed 200 sub-steps per step, trapezoid of its forces.
// Monotone sub-steps do not change a rate-independent law's path, so the twin's forces agree
// with the law's at every sample; the trapezoid is exact except on the sub-step holding a
// kink, where its error is at most |jump of slope| h^2 / 8.
template <class Law>
struct FineQuadrature {
  typename Law::State s{};
  double in = 0, ret = 0;
  void to(const typename Law::Coeffs& c, double x) {
    const double x0 = s.xi;
    const int n = 200;
    for (int k = 1; k <= n; ++k) {
      const double a = s.xi, b = x0 + (x - x0) * k / n;
      const double fb = Law::advance(c, s, b);
      // From a on the branch now taken: a drop to 2b at a reversal is a vertical jump at a, which
      // does no work (the gross reading drops after every short reload from 2b).
      const double fa = Law::force_at(c, s, a);
      const double w = 0.5 * (fa + fb) * (b - a);
      if (b > a) in += w; else ret -= w;
    }
  }
};

// max_slope(state): the steepest branch the law has used so far (for the quadrature bound).
// force_roundoff: relative agreement of the law's and the twin's forces (their sums differ in
// round-off only).
template <class Law, class MaxSlope>
void check_energy_bookkeeping(const typename Law::Coeffs& c, MaxSlope max_slope, unsigned seed,
                              double force_roundoff = 1e-12) {
  std::mt19937 rng(seed);
  const double xi_max = 1e-4;
  for (int trial = 0; trial < 20; ++trial) {
    const auto xs = random_path(rng, xi_max, 60);
    typename Law::State s{};
    FineQuadrature<Law> fine;
    double h_max = 0.0, k_max = 0.0;
    double last_zero_in = 0.0, last_zero_ret = 0.0;
    for (std::size_t k = 1; k < xs.size(); ++k) {
      h_max = std::max(h_max, std::abs(xs[k] - xs[k - 1]) / 200.0);
      Law::advance(c, s, xs[k]);
      fine.to(c, xs[k]);
      k_max = std::max(k_max, max_slope(s));
      BOOST_REQUIRE_SMALL(s.phi - fine.s.phi, force_roundoff * k_max * xi_max);
      // Never more returned than received: what is left (dissipated) is never negative.
      const double scale = 1e-12 * (s.ledger.work_in + 1e-30);
      BOOST_REQUIRE_GE(s.ledger.dissipated(), -scale);
      BOOST_REQUIRE_GE(s.ledger.stored, -scale);
      if (xs[k] == 0.0) {  // a closed cycle: back at zero overlap
        BOOST_REQUIRE_LE(s.ledger.work_returned - last_zero_ret,
                         s.ledger.work_in - last_zero_in + scale);
        BOOST_REQUIRE_SMALL(s.ledger.stored, 1e-30 + scale);
        last_zero_in = s.ledger.work_in;
        last_zero_ret = s.ledger.work_returned;
      }
    }
    // The ledger agrees with the independent quadrature: the bound is one kink error per
    // step at most (a law has at most two kinks on a monotone piece).
    const double tol = 2.0 * xs.size() * k_max * h_max * h_max / 8.0 + 1e-12 * fine.in;
    BOOST_CHECK_SMALL(s.ledger.work_in - fine.in, tol);
    BOOST_CHECK_SMALL(s.ledger.work_returned - fine.ret, tol);
    // in - returned = dissipated once the contact is over.
    BOOST_CHECK_SMALL(s.ledger.work_in - s.ledger.work_returned - s.ledger.dissipated(),
                      1e-12 * s.ledger.work_in);
  }
}

}  // namespace

BOOST_AUTO_TEST_CASE(walton_random_paths_never_create_energy) {
  for (double e : {0.3, 0.7, 0.9, 1.0}) {
    const double k1 = 1e5, k2 = k1 / (e * e);
    check_energy_bookkeeping<WaltonLaw>({k1, k2}, [&](const WaltonLaw::State&) { return k2; }, 11);
  }
}

BOOST_AUTO_TEST_CASE(pournin_random_paths_never_create_energy) {
  for (double e : {0.3, 0.7, 0.9, 1.0})
    for (double a_frac : {0.1, 0.5, 0.99, 1.0}) {  // alpha as a fraction of its bound e^2
      const double e2 = e * e, alpha = a_frac * e2, k1 = 1e5;
      check_energy_bookkeeping<PourninLaw>(
          {k1, alpha * k1, e2}, [&](const PourninLaw::State& s) { return std::max(k1, s.k2a); }, 23);
    }
}

// The gross reading (e^2 W - R) on the same paths: its ledger too is exact, and it never gives
// back more than it received (tests/test_gross.cpp checks its ratio). Its target is a
// difference of two sums that grow along the whole path (60 runs here without a fresh contact),
// and the twin adds 200 times more terms: the knees, hence the forces, agree to the round-off of
// W, not of the force (observed within 1e-11 k xi_max; we allow 1e-10).
BOOST_AUTO_TEST_CASE(pournin_gross_random_paths_never_create_energy) {
  for (double e : {0.3, 0.7, 0.9, 1.0})
    for (double a_frac : {0.1, 0.5, 0.99, 1.0}) {
      const double e2 = e * e, alpha = a_frac * e2, k1 = 1e5;
      check_energy_bookkeeping<PourninGrossLaw>(
          {k1, alpha * k1, e2}, [&](const PourninGrossLaw::State& s) { return std::max(k1, s.k2a); }, 29, 1e-10);
    }
}

// Along any path the paper's model stays between 2b and the virgin line, and E never falls
// below the energy of 2b: the invariant E - k2b xi^2/2 >= 0 that makes every unloading give
// back at most E (README, "The bound on alpha").
BOOST_AUTO_TEST_CASE(pournin_path_stays_between_2b_and_virgin_line) {
  std::mt19937 rng(5);
  const PourninLaw::Coeffs c{2e5, 0.4 * 2e5, 0.81};
  for (int trial = 0; trial < 50; ++trial) {
    PourninLaw::State s{};
    for (double x : random_path(rng, 1e-4, 80)) {
      PourninLaw::advance(c, s, x);
      const double tol = 1e-9 * c.k1 * 1e-4;
      BOOST_REQUIRE_LE(s.phi, c.k1 * x + tol);
      BOOST_REQUIRE_GE(s.phi, c.k2b * x - tol);
      BOOST_REQUIRE_GE(s.E - 0.5 * c.k2b * x * x, -tol * 1e-4);
    }
  }
}

// Single contact: Eqs. (26)-(27) give back e^2 of the energy brought, exactly; the path reports
// its branches: loading (1), then 2a above the knee xi_max (1 - e^2)/(1 - alpha), 2b below it.
BOOST_AUTO_TEST_CASE(pournin_single_cycle_returns_e2_E) {
  for (double e : {0.2, 0.5, 0.9})
    for (double a_frac : {0.05, 0.5, 1.0}) {
      const double e2 = e * e, alpha = a_frac * e2, knee = 1e-4 * (1 - e2) / (1 - alpha);
      const PourninLaw::Coeffs c{1e5, alpha * 1e5, e2};
      PourninLaw::State s{};
      for (int k = 1; k <= 100; ++k) {
        PourninLaw::advance(c, s, 1e-6 * k);
        BOOST_REQUIRE(s.branch == Branch::loading);
      }
      const double E = s.E;
      BOOST_CHECK_CLOSE_FRACTION(E, 0.5 * 1e5 * 1e-8, 1e-12);
      for (int k = 99; k >= 0; --k) {
        PourninLaw::advance(c, s, 1e-6 * k);
        if (std::abs(1e-6 * k - knee) > 1e-9)
          BOOST_REQUIRE(s.branch == (1e-6 * k > knee ? Branch::unloading : Branch::final_elastic));
      }
      BOOST_CHECK_CLOSE_FRACTION(s.ledger.work_returned, e2 * E, 1e-12);
      BOOST_CHECK_CLOSE_FRACTION(s.ledger.dissipated(), (1 - e2) * E, 1e-12);
      BOOST_CHECK_EQUAL(s.clamped_chord + s.clamped_drop, 0);
    }
}

// The 2a cap (models/pournin.hpp, plan): a single contact loaded to xi, unloaded with the cap
// kappa k1 below its own 2a slope k1 (1 - 2 alpha + alpha e^2)/(e^2 - alpha) (1.306 k1 at
// e = 0.9, alpha = e^2/2). The line keeps (xi, phi) and the capped slope down to 2b, so its knee
// is xi (kappa - 1)/(kappa - alpha) and it gives back
//   e_c^2 E = (1 - (1 - alpha)(kappa - 1)/(kappa - alpha)) E,
// more than e^2 E (which the same formula gives at kappa = the uncapped slope). Both readings
// are the same law on one loading. A cap above the slope changes nothing (bitwise); one below
// k1 acts as k1 (the chord: everything given back).
BOOST_AUTO_TEST_CASE(pournin_cap_of_the_2a_slope) {
  const double e2 = 0.81, alpha = 0.405, k1 = 1e5, xi = 1e-4;
  const double own = (1 - 2 * alpha + alpha * e2) / (e2 - alpha);
  for (double kappa_set : {0.5, 1.05, 1.2, own * 1.0001, 11.0}) {
    const double kappa = std::max(kappa_set, 1.0);
    BOOST_TEST_INFO("kappa " << kappa);
    const PourninLaw::Coeffs c{k1, alpha * k1, e2, kappa_set * k1}, free{k1, alpha * k1, e2};
    PourninLaw::State s{}, f{};
    for (int k = 1; k <= 100; ++k) { PourninLaw::advance(c, s, xi * k / 100); PourninLaw::advance(free, f, xi * k / 100); }
    const double E = s.E;
    for (int k = 99; k >= 0; --k) { PourninLaw::advance(c, s, xi * k / 100); PourninLaw::advance(free, f, xi * k / 100); }
    const bool binds = kappa < own;
    BOOST_CHECK_EQUAL(s.capped, binds ? 1 : 0);
    BOOST_CHECK_CLOSE_FRACTION(s.k2a, binds ? kappa * k1 : own * k1, 1e-12);
    const double ec2 = binds ? 1 - (1 - alpha) * (kappa - 1) / (kappa - alpha) : e2;
    BOOST_CHECK_CLOSE_FRACTION(s.ledger.work_returned, ec2 * E, 1e-12);
    if (binds) BOOST_CHECK_GT(s.ledger.work_returned, 1.001 * e2 * E);
    else BOOST_CHECK_EQUAL(s.ledger.work_returned, f.ledger.work_returned);
  }
  // the formula at the uncapped slope is e^2: the derivation's check
  BOOST_CHECK_CLOSE_FRACTION(1 - (1 - alpha) * (own - 1) / (own - alpha), e2, 1e-12);
}

// The cap never makes energy. Random walks of the overlap (reversals at random, both readings,
// caps from 0.5 k1 to 4 k1), checked at every step: E = W - R >= 0 (the contact never gave back
// more than it was given) and at the end, back at 0, work returned <= work in. (plan()'s E test
// fires 24,000 times in these walks at the floor k1, where the capped line retraces a reload;
// without it E reaches -9e-16 of the loading energy there, round-off, within the -1e-12 allowed:
// the mutation list counts that test as equivalent, with the argument in plan().)
template <class Law>
void walk_with_cap(double kappa, unsigned seed, int& capped, double& worst) {
  const double k1 = 1e5, e2 = 0.81, alpha = 0.405;
  const typename Law::Coeffs c{k1, alpha * k1, e2, kappa * k1};
  typename Law::State s{};
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  double x = 0, v = 1e-7;
  for (int k = 0; k < 4000; ++k) {
    if (u(rng) < 0.08) v = -v * (0.3 + 1.4 * u(rng));  // a reversal, a new speed
    x = std::max(0.0, std::min(x + v, 2e-4));
    if (x == 0.0 || x == 2e-4) v = -v;
    Law::advance(c, s, x);
    worst = std::min(worst, s.E / (0.5 * k1 * 4e-8));
  }
  for (double y = x; y > 0; y -= 1e-7) Law::advance(c, s, std::max(y - 1e-7, 0.0));
  BOOST_CHECK_LE(s.ledger.work_returned, s.ledger.work_in * (1 + 1e-12));
  capped += s.capped;
}
BOOST_AUTO_TEST_CASE(pournin_cap_never_makes_energy) {
  for (double kappa : {0.5, 1.0, 1.5, 4.0}) {
    int capped = 0;
    double worst = 0;
    for (unsigned seed = 1; seed <= 20; ++seed) {
      walk_with_cap<PourninLaw>(kappa, seed, capped, worst);
      walk_with_cap<PourninGrossLaw>(kappa, seed, capped, worst);
    }
    BOOST_TEST_INFO("kappa " << kappa);
    BOOST_CHECK_GT(capped, 5);  // the cap is exercised (6 .. hundreds of times)
    BOOST_CHECK_GE(worst, -1e-12);
  }
}

// The bound on alpha, on the law's own numbers: load a contact to xi, take phi and E from its
// state, and plan the unloading (Eqs. 26-27). At or below e^2 the knee is where the README derives
// it, xi (1 - e^2)/(1 - alpha), and the 2a slope is k1 (1 - 2 alpha + alpha e^2)/(e^2 - alpha), no
// fallback (at alpha = e^2, a vertical drop to 2b). Above e^2 Eqs. (26)-(27) as printed put the
// knee beyond xi, and the 2a line reaches xi = 0 with a positive force: it would give back
// phi xi - k2a xi^2 / 2 > E; plan() does not follow it (a drop to 2b, counted).
BOOST_AUTO_TEST_CASE(alpha_above_e2_returns_more_than_brought) {
  const double e2 = 0.81, k1 = 1e5, xi = 1e-4;
  for (double alpha : {0.1, 0.5, 0.81, 0.82, 0.9, 0.95}) {
    BOOST_TEST_INFO("alpha " << alpha);
    const PourninLaw::Coeffs c{k1, alpha * k1, e2};
    PourninLaw::State s{};
    for (int k = 1; k <= 100; ++k) PourninLaw::advance(c, s, xi * k / 100);
    BOOST_REQUIRE_CLOSE_FRACTION(s.E, 0.5 * k1 * xi * xi, 1e-12);
    BOOST_REQUIRE_CLOSE_FRACTION(s.phi, k1 * xi, 1e-12);
    const PourninLaw::Unloading u = PourninLaw::plan(c, s.xi, s.phi, e2 * s.E);  // T = e^2 E
    if (alpha < e2) {
      BOOST_CHECK_CLOSE_FRACTION(u.xx, xi * (1 - e2) / (1 - alpha), 1e-12);
      BOOST_CHECK_CLOSE_FRACTION(u.k2a, k1 * (1 - 2 * alpha + alpha * e2) / (e2 - alpha), 1e-12);
      BOOST_CHECK_EQUAL(u.chord + u.drop, 0);
    } else if (alpha == e2) {  // the knee at xi: a vertical drop to 2b, not a clamp
      BOOST_CHECK_EQUAL(u.xx, xi);
      BOOST_CHECK_CLOSE_FRACTION(u.fr, alpha * k1 * xi, 1e-12);
      BOOST_CHECK_CLOSE_FRACTION(u.k2a, alpha * k1, 1e-12);
      BOOST_CHECK_EQUAL(u.chord + u.drop, 0);
    } else {
      const double xx = (s.phi * xi - 2 * e2 * s.E) / (s.phi - c.k2b * xi);  // Eq. (27)
      const double k2a = (s.phi - c.k2b * xx) / (xi - xx);                    // Eq. (26)
      BOOST_CHECK_GT(xx, xi);
      BOOST_CHECK_GT(s.phi * xi - 0.5 * k2a * xi * xi, s.E);  // more than was brought
      BOOST_CHECK_EQUAL(u.drop, 1);
      BOOST_CHECK_EQUAL(u.xx, xi);
    }
  }
}

// What the implemented law does above the bound (alpha in (e^2, 1), Params refuses it, so the
// coefficients are built by hand): its drop to 2b keeps it from creating energy, but it gives
// back alpha E, not e^2 E: the contact restitutes sqrt(alpha) instead of e_n, so the
// calibration cannot be met. That, not energy creation, is why Params refuses alpha > e_n^2.
BOOST_AUTO_TEST_CASE(law_above_the_bound_misses_its_restitution) {
  const double e2 = 0.81;
  for (double alpha : {0.85, 0.9, 0.99}) {
    const PourninLaw::Coeffs c{1e5, alpha * 1e5, e2};
    PourninLaw::State s{};
    for (int k = 1; k <= 100; ++k) PourninLaw::advance(c, s, 1e-6 * k);
    const double E = s.E;
    for (int k = 99; k >= 0; --k) PourninLaw::advance(c, s, 1e-6 * k);
    BOOST_CHECK_EQUAL(s.clamped_drop, 1);
    BOOST_CHECK_CLOSE_FRACTION(s.ledger.work_returned, alpha * E, 1e-12);
    BOOST_CHECK_GT(s.ledger.work_returned, e2 * E * 1.04);
  }
}

// Sec. VI: "E_d / E = 1 - e^2 independently of the loading-unloading history". With E the
// gross work of all loading phases this is false after a partial unloading; with E the net
// work at the start of the last unloading it holds exactly.
BOOST_AUTO_TEST_CASE(pournin_ratio_holds_for_net_energy_at_last_unloading) {
  const double e2 = 0.81;
  const PourninLaw::Coeffs c{1e5, 0.5 * 1e5, e2};
  PourninLaw::State s{};
  auto go = [&](double from, double to, int n) {
    for (int k = 1; k <= n; ++k) PourninLaw::advance(c, s, from + (to - from) * k / n);
  };
  go(0, 1e-4, 50);
  go(1e-4, 0.7e-4, 20);   // partial unloading
  go(0.7e-4, 1.2e-4, 40); // reloading at k(1) beyond the first maximum
  const double E_last = s.E;
  go(1.2e-4, 0, 80);
  BOOST_REQUIRE_EQUAL(s.clamped_chord + s.clamped_drop, 0);
  const double D = s.ledger.dissipated(), W = s.ledger.work_in;
  BOOST_CHECK_CLOSE_FRACTION(D / E_last, 1 - e2, 1e-12);
  BOOST_CHECK_LT(D / W, (1 - e2) * (1 - 1e-3));  // gross work: less than 1 - e^2
}

// Walton: a single cycle dissipates 1 - e^2 (e^2 = k1/k2); a cycle on the elastic line
// dissipates nothing; and the README's reading of Eq. (13): reversals inside the force-free zone
// (below the plastic overlap p, zero force), upwards or downwards, leave the elastic line where
// it is, so reloading starts at p whatever the path did below it. (Read literally, Eq. 13 would
// anchor the line at the last reversal, (xi, 0), and the force would start there.)
BOOST_AUTO_TEST_CASE(walton_cycles) {
  const double e = 0.8, k1 = 1e5, k2 = k1 / (e * e), top = 1e-4, p = top * (1 - e * e);
  const WaltonLaw::Coeffs c{k1, k2};
  WaltonLaw::State s{};
  auto go = [&](double from, double to) {
    for (int k = 1; k <= 40; ++k) WaltonLaw::advance(c, s, from + (to - from) * k / 40);
  };
  go(0, top);
  const double E = s.ledger.work_in;
  BOOST_CHECK_CLOSE_FRACTION(E, 0.5 * k1 * top * top, 1e-12);
  BOOST_CHECK(s.branch == Branch::loading);
  go(top, 0.8 * top);
  BOOST_CHECK(s.branch == Branch::unloading);
  BOOST_CHECK_CLOSE_FRACTION(s.phi, k1 * top - k2 * 0.2 * top, 1e-12);
  go(0.8 * top, 0.9 * top);  // elastic reloading: back up the same line
  BOOST_CHECK(s.branch == Branch::reloading);
  BOOST_CHECK_CLOSE_FRACTION(s.phi, k1 * top - k2 * 0.1 * top, 1e-12);
  go(0.9 * top, top);
  BOOST_CHECK_CLOSE_FRACTION(s.ledger.work_in - s.ledger.work_returned, E, 1e-12);
  BOOST_CHECK_CLOSE_FRACTION(s.ledger.dissipated(), E - 0.5 * s.phi * s.phi / k2, 1e-12);
  go(top, 0.0);
  BOOST_CHECK_CLOSE_FRACTION(s.ledger.dissipated() / E, 1 - e * e, 1e-12);
  BOOST_CHECK(s.branch == Branch::force_free);
  BOOST_CHECK_EQUAL(s.phi, 0.0);
  const Ledger before = s.ledger;
  go(0.0, 0.6 * p);        // reversal at zero force, upwards
  go(0.6 * p, 0.3 * p);    // and downwards, still force free
  go(0.3 * p, 0.999 * p);  // up again: no force below the plastic overlap
  BOOST_CHECK_EQUAL(s.phi, 0.0);
  BOOST_CHECK(s.branch == Branch::force_free);
  BOOST_CHECK_EQUAL(s.ledger.work_in, before.work_in);  // no work in the force-free zone
  go(0.999 * p, 1.5 * p);
  BOOST_CHECK_CLOSE_FRACTION(s.phi, k2 * 0.5 * p, 1e-9);
  BOOST_CHECK(s.branch == Branch::reloading);
  BOOST_CHECK_EQUAL(s.reversals, 6);
}

// Viscoelastic law on a smooth prescribed overlap xi = A (1 - cos w t), back at zero (a closed
// cycle) every period: at every instant, in - returned - stored is the dashpot's work so far,
//   c A^2 w^2 (t/2 - sin(2 w t)/(4 w))   (c xi'^2 integrated),
// since the spring's share, k xi^2 / 2, is what is stored. The ledger is a trapezoid in (xi, phi)
// on samples h apart, whose relative error on this path is O((w h)^2); (w h)^2 bounds it with
// margin (relative to the dashpot's work over a period, not to a value near zero).
BOOST_AUTO_TEST_CASE(viscoelastic_ledger_is_dashpot_work) {
  const Viscoelastic::Params p = Viscoelastic::Params::calibrate(ContactSpec{0.7, 0.7, 1e-3});
  const double m = 0.01, T = 1e-3, w = 2 * pi / T, A = 1e-5, h = T / 2000, c = p.cn * m;
  Viscoelastic::NormalState s{};
  auto dashpot = [&](double t) { return c * A * A * w * w * (0.5 * t - std::sin(2 * w * t) / (4 * w)); };
  for (int k = 0; k <= 4000; ++k) {
    const double t = k * h;
    Viscoelastic::normal_force(p, s, NormalGeometry{A * (1 - std::cos(w * t)), A * w * std::sin(w * t), m});
    if (k % 250 == 0) {
      BOOST_TEST_INFO("t = " << t);
      BOOST_CHECK_SMALL(s.ledger.dissipated() - dashpot(t), (w * h) * (w * h) * dashpot(T));
    }
  }
  BOOST_CHECK_CLOSE_FRACTION(s.ledger.dissipated(), dashpot(2 * T), (w * h) * (w * h));
  BOOST_CHECK_SMALL(s.ledger.stored, 1e-30);
  BOOST_CHECK_LE(s.ledger.work_returned, s.ledger.work_in);
  BOOST_CHECK_EQUAL(s.reversals, 3);
}

// --- tangential springs (models/scalar_tangential.hpp) -------------------------------------

// Sliding (Eq. 8): the force stays at the limit, the spring is cut back to the virgin line's
// point that carries it, and the ledger books the work of the force actually applied: the
// trapezoid of the applied forces along the spring's length, step by step (on each sliding step
// limit x the slip, the friction work). What is stored is only the cut spring.
BOOST_AUTO_TEST_CASE(sliding_cuts_the_spring_to_the_coulomb_force) {
  const WaltonLaw::Coeffs c{1e5, 2e5};
  WaltonLaw::State s{};
  TangentialGeometry g;
  const double limit = 3.0;  // mu phi_n
  double applied = 0.0, f_prev = 0.0, len_prev = 0.0;
  int sliding = 0;
  for (int k = 1; k <= 100; ++k) {
    const Vec3 inc(1e-6, 0.5e-6, 0);
    g.increment = inc;
    g.overlap += inc;
    const double len = g.overlap.norm();
    const Vec3 f = ScalarTangential<WaltonLaw>::force(c, s, g, limit);
    applied += 0.5 * (f_prev + f.norm()) * (len - len_prev);
    f_prev = f.norm();
    len_prev = g.overlap.norm();
    BOOST_REQUIRE_LE(f.norm(), limit * (1 + 1e-12));
    if (len * c.k1 > limit) {  // beyond the limit: sliding
      ++sliding;
      BOOST_CHECK(s.branch == Branch::sliding);
      BOOST_CHECK_CLOSE_FRACTION(g.overlap.norm(), limit / c.k1, 1e-12);
      BOOST_CHECK_CLOSE_FRACTION(f.norm(), limit, 1e-12);
      BOOST_CHECK_SMALL((f.normalized() - g.overlap.normalized()).norm(), 1e-12);
    } else {
      BOOST_CHECK_CLOSE_FRACTION(f.norm(), c.k1 * len, 1e-12);
    }
  }
  BOOST_CHECK_GT(sliding, 50);
  BOOST_CHECK_CLOSE_FRACTION(s.ledger.work_in, applied, 1e-12);
  BOOST_CHECK_EQUAL(s.ledger.work_returned, 0.0);
  BOOST_CHECK_CLOSE_FRACTION(s.ledger.stored, 0.5 * limit * limit / c.k2, 1e-12);
  BOOST_CHECK_CLOSE_FRACTION(s.ledger.dissipated(), applied - 0.5 * limit * limit / c.k2, 1e-12);
}

BOOST_AUTO_TEST_CASE(viscoelastic_sliding_state_reproduces_capped_force) {
  const Viscoelastic::Params p = Viscoelastic::Params::calibrate(ContactSpec{0.9, 0.6, 1e-4, 0.3});
  Viscoelastic::TangentialState s{};
  TangentialGeometry g;
  g.m_t = 0.01;
  g.rate = Vec3(0.05, 0, 0);
  g.increment = Vec3(1e-5, 0, 0);
  g.overlap = g.increment;
  const double phi_n = 1.0;
  const Vec3 f = Viscoelastic::tangential_force(p, s, g, phi_n);
  BOOST_CHECK_CLOSE_FRACTION(f.norm(), 0.3 * phi_n, 1e-12);
  const Vec3 law = p.kt * g.m_t * g.overlap + p.ct * g.m_t * g.rate;
  BOOST_CHECK_SMALL((law - f).norm(), 1e-12);
  BOOST_CHECK(s.branch == Branch::sliding);
}

BOOST_AUTO_TEST_CASE(spring_through_zero_starts_anew_in_the_new_direction) {
  const PourninLaw::Coeffs c{1e5, 0.5e5, 0.81};
  PourninLaw::State s{};
  TangentialGeometry g;
  const double inf = std::numeric_limits<double>::infinity();
  g.increment = g.overlap = Vec3(2e-6, 0, 0);
  ScalarTangential<PourninLaw>::force(c, s, g, inf);
  g.increment = Vec3(-3e-6, 0, 0);
  g.overlap += g.increment;  // now -1e-6 x
  const Vec3 f = ScalarTangential<PourninLaw>::force(c, s, g, inf);
  BOOST_CHECK_CLOSE_FRACTION(f.x(), -c.k1 * 1e-6, 1e-12);  // virgin loading, new direction
  BOOST_CHECK(s.branch == Branch::loading);
  BOOST_CHECK_CLOSE_FRACTION(s.E, 0.5 * c.k1 * 1e-12, 1e-12);
}

BOOST_AUTO_TEST_CASE(walton_spring_with_no_force_slips_to_zero) {
  const WaltonLaw::Coeffs c{1e5, 4e5};
  WaltonLaw::State s{};
  TangentialGeometry g;
  const double inf = std::numeric_limits<double>::infinity();
  auto move = [&](double dx) {
    g.increment = Vec3(dx, 0, 0);
    g.overlap += g.increment;
    return ScalarTangential<WaltonLaw>::force(c, s, g, inf);
  };
  for (int k = 0; k < 10; ++k) move(1e-6);
  move(-1e-6);
  move(-1e-6);
  BOOST_CHECK_GT(g.overlap.norm(), 0.0);
  move(-1e-6);  // 7e-6, below the plastic offset 1e-5 - 1/k2 = 7.5e-6: no force, no spring
  BOOST_CHECK_EQUAL(g.overlap.norm(), 0.0);
  const Vec3 f = move(-1e-6);  // loads at once in the opposite direction, on the virgin line
  BOOST_CHECK_CLOSE_FRACTION(f.x(), -c.k1 * 1e-6, 1e-12);
}

// Eq. (8) with a tensile normal force (the viscoelastic dashpot near the end of a contact): no
// friction at all, for any finite mu; the viscoelastic spring is cut so that its law gives zero
// (k xi + c xi' = 0), the scalar laws' springs to zero length. mu = inf has no limit at all.
BOOST_AUTO_TEST_CASE(tensile_normal_force_carries_no_friction) {
  BOOST_CHECK_EQUAL(coulomb_limit(0.3, -2.0), 0.0);
  BOOST_CHECK_CLOSE_FRACTION(coulomb_limit(0.3, 2.0), 0.6, 1e-15);
  BOOST_CHECK(std::isinf(coulomb_limit(std::numeric_limits<double>::infinity(), -2.0)));
  const Viscoelastic::Params p = Viscoelastic::Params::calibrate(ContactSpec{0.3, 0.6, 1e-4, 0.3});
  Viscoelastic::TangentialState vs{};
  TangentialGeometry g;
  g.m_t = 0.01;
  g.rate = Vec3(0.05, 0, 0);
  g.increment = g.overlap = Vec3(1e-6, 0, 0);
  const Vec3 fv = Viscoelastic::tangential_force(p, vs, g, -1.0);
  BOOST_CHECK_EQUAL(fv.norm(), 0.0);
  BOOST_CHECK(vs.branch == Branch::sliding);
  BOOST_CHECK_SMALL((p.kt * g.overlap + p.ct * g.rate).norm(), 1e-12 * (p.ct * g.rate).norm());
  const WaltonLaw::Coeffs c{1e5, 2e5};
  WaltonLaw::State ws{};
  TangentialGeometry h;
  h.increment = h.overlap = Vec3(0, 2e-6, 0);
  const Vec3 fw = ScalarTangential<WaltonLaw>::force(c, ws, h, coulomb_limit(0.3, -1.0));
  BOOST_CHECK_EQUAL(fw.norm(), 0.0);
  BOOST_CHECK_EQUAL(h.overlap.norm(), 0.0);
}

// The paper's tangential spring after sliding restarts as a virgin loading to the cut point:
// E = k1 cut^2 / 2 (what its law holds there), so unloading it to zero gives back e^2 E, as any
// single unloading does (Eqs. 26-27).
BOOST_AUTO_TEST_CASE(pournin_spring_after_sliding_gives_back_e2_of_its_cut_energy) {
  const PourninLaw::Coeffs c{1e5, 0.3e5, 0.64};
  const double limit = 3.0, cut = limit / c.k1;
  PourninLaw::State s{};
  TangentialGeometry g;
  auto move = [&](double dx) {
    g.increment = Vec3(dx, 0, 0);
    g.overlap += g.increment;
    return ScalarTangential<PourninLaw>::force(c, s, g, limit);
  };
  for (int k = 0; k < 60; ++k) move(1e-6);  // slides from 3e-5 on
  BOOST_REQUIRE(s.branch == Branch::sliding);
  BOOST_REQUIRE_CLOSE_FRACTION(g.overlap.x(), cut, 1e-12);
  const double returned = s.ledger.work_returned;
  for (int k = 0; k < 30; ++k) move(-1e-6);
  BOOST_REQUIRE_SMALL(g.overlap.norm(), 1e-18);
  BOOST_CHECK_CLOSE_FRACTION(s.ledger.work_returned - returned, c.e2 * 0.5 * c.k1 * cut * cut, 1e-9);
  BOOST_CHECK_EQUAL(s.clamped_chord + s.clamped_drop, 0);
}

// A viscoelastic contact that opens at rate v starts its ledger at the dashpot's jump (0, c v):
// along xi = v t the force k xi + c v is linear in xi, so the trapezoids are exact and the work
// is k X^2/2 + c v X. The same in the tangential direction.
BOOST_AUTO_TEST_CASE(viscoelastic_ledger_starts_at_the_dashpot_jump) {
  const Viscoelastic::Params p = Viscoelastic::Params::calibrate(ContactSpec{0.5, 0.6, 1e-4, 0.5});
  const double m = 0.01, v = 0.2, h = 1e-7, X = 50 * v * h;
  Viscoelastic::NormalState s{};
  for (int k = 1; k <= 50; ++k) Viscoelastic::normal_force(p, s, NormalGeometry{v * h * k, v, m});
  BOOST_CHECK_CLOSE_FRACTION(s.ledger.work_in, 0.5 * p.kn * m * X * X + p.cn * m * v * X, 1e-12);
  Viscoelastic::TangentialState t{};
  TangentialGeometry g;
  g.m_t = m;
  g.rate = Vec3(0, v, 0);
  for (int k = 1; k <= 50; ++k) {
    g.increment = Vec3(0, v * h, 0);
    g.overlap += g.increment;
    Viscoelastic::tangential_force(p, t, g, 1e6);
  }
  BOOST_CHECK(t.branch == Branch::none);  // never at the Coulomb limit
  BOOST_CHECK_CLOSE_FRACTION(t.ledger.work_in, 0.5 * p.kt * m * X * X + p.ct * m * v * X, 1e-12);
}

// After a reloading, Eq. (27) can put the knee below zero (e^2 E > phi xi / 2: more to give back
// than the chord to the origin holds); the law then unloads along that chord, phi = phi_r x/xi_r,
// giving back phi_r xi_r / 2, and counts it (README, "knee outside [0, xi]").
BOOST_AUTO_TEST_CASE(pournin_unloads_along_the_chord_when_the_knee_is_negative) {
  const PourninLaw::Coeffs c{1e5, 0.405e5, 0.81};
  PourninLaw::State s{};
  auto go = [&](double from, double to, int n) {
    for (int k = 1; k <= n; ++k) PourninLaw::advance(c, s, from + (to - from) * k / n);
  };
  go(0, 1e-4, 50);
  go(1e-4, 0.5e-4, 50);
  go(0.5e-4, 0.55e-4, 20);  // reloading at k(1)
  const double xr = s.xi, fr = s.phi, returned = s.ledger.work_returned;
  BOOST_REQUIRE_GT(c.e2 * s.E, 0.5 * fr * xr);
  for (int k = 1; k <= 55; ++k) {
    const double x = xr * (55 - k) / 55;
    PourninLaw::advance(c, s, x);
    BOOST_REQUIRE_SMALL(s.phi - fr * x / xr, 1e-12 * fr);
  }
  BOOST_CHECK_EQUAL(s.clamped_chord, 1);
  BOOST_CHECK_CLOSE_FRACTION(s.ledger.work_returned - returned, 0.5 * fr * xr, 1e-12);
}

// The exact work along a piecewise-linear path (models/piecewise.hpp, every ledger of Walton and
// the paper's model): f(x) = |x - 1| + |x - 2| against its integrals by hand, both ways and with
// the kinks in either order; a kink outside or not finite changes nothing.
// A single step of a law rarely crosses two kinks, so the random paths above seldom exercise the
// ordering; this does, in both directions.
BOOST_AUTO_TEST_CASE(piecewise_work_with_kinks_in_any_order) {
  auto f = [](double x) { return std::abs(x - 1) + std::abs(x - 2); };
  // On [0, 1]: 3 - 2x, integral 2; on [1, 2]: 1, integral 1; on [2, 3]: 2x - 3, integral 2.
  const double whole = 5.0, part = 0.75 + 1 + 0.75;  // [0.5, 2.5]: f runs 2 -> 1, 1, 1 -> 2
  for (const std::array<double, 2>& k : {std::array<double, 2>{1, 2}, std::array<double, 2>{2, 1}}) {
    BOOST_CHECK_CLOSE_FRACTION(integrate_linear_pieces(f, 0.0, 3.0, k), whole, 1e-15);
    BOOST_CHECK_CLOSE_FRACTION(integrate_linear_pieces(f, 3.0, 0.0, k), -whole, 1e-15);
    BOOST_CHECK_CLOSE_FRACTION(integrate_linear_pieces(f, 0.5, 2.5, k), part, 1e-15);
    BOOST_CHECK_CLOSE_FRACTION(integrate_linear_pieces(f, 2.5, 0.5, k), -part, 1e-15);
  }
  const std::array<double, 4> extra{2.0, std::nan(""), 1.0, 7.0};  // one outside, one not finite
  BOOST_CHECK_CLOSE_FRACTION(integrate_linear_pieces(f, 3.0, 0.0, extra), -whole, 1e-15);
  BOOST_CHECK_CLOSE_FRACTION(integrate_linear_pieces(f, 1.0, 3.0, std::array<double, 2>{1, 2}), 1 + 2.0, 1e-15);
  BOOST_CHECK_EQUAL(integrate_linear_pieces(f, 2.0, 2.0, std::array<double, 2>{1, 2}), 0.0);
}
