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

// Single contact: Eqs. (26)-(27) give back e^2 of the energy brought, exactly.
BOOST_AUTO_TEST_CASE(pournin_single_cycle_returns_e2_E) {
  for (double e : {0.2, 0.5, 0.9})
    for (double a_frac : {0.05, 0.5, 1.0}) {
      const double e2 = e * e;
      const PourninLaw::Coeffs c{1e5, a_frac * e2 * 1e5, e2};
      PourninLaw::State s{};
      for (int k = 1; k <= 100; ++k) PourninLaw::advance(c, s, 1e-6 * k);
      const double E = s.E;
      BOOST_CHECK_CLOSE_FRACTION(E, 0.5 * 1e5 * 1e-8, 1e-12);
      for (int k = 99; k >= 0; --k) PourninLaw::advance(c, s, 1e-6 * k);
      BOOST_CHECK_CLOSE_FRACTION(s.ledger.work_returned, e2 * E, 1e-12);
      BOOST_CHECK_CLOSE_FRACTION(s.ledger.dissipated(), (1 - e2) * E, 1e-12);
      BOOST_CHECK_EQUAL(s.clamped_chord + s.clamped_drop, 0);
    }
}

// The bound on alpha: above e^2, Eqs. (26)-(27) applied as printed make the single contact
// give back more than it received (the knee falls beyond xi; the 2a line reaches xi = 0 with a
// positive force). The area under that line is phi xi - k2a xi^2 / 2.
BOOST_AUTO_TEST_CASE(alpha_above_e2_returns_more_than_brought) {
  const double e2 = 0.81, k1 = 1.0, xi = 1.0, phi = k1 * xi, E = 0.5 * k1 * xi * xi;
  for (double alpha : {0.82, 0.9, 0.95}) {
    const double k2b = alpha * k1;
    const double xx = (phi * xi - 2 * e2 * E) / (phi - k2b * xi);  // Eq. (27)
    BOOST_CHECK_GT(xx, xi);
    const double k2a = (phi - k2b * xx) / (xi - xx);                 // Eq. (26)
    const double returned = phi * xi - 0.5 * k2a * xi * xi;         // never reaches the knee
    BOOST_CHECK_GT(returned, E);
  }
  // At or below the bound the knee lies in [0, xi] and the law gives back e^2 E (see
  // pournin_single_cycle_returns_e2_E).
  for (double alpha : {0.1, 0.5, 0.81}) {
    const double xx = (phi * xi - 2 * e2 * E) / (phi - alpha * k1 * xi);
    BOOST_CHECK_GE(xx, 0.0);
    BOOST_CHECK_LE(xx, xi * (1 + 1e-12));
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
// dissipates nothing; reloading from the force-free zone starts at the plastic overlap.
BOOST_AUTO_TEST_CASE(walton_cycles) {
  const double e = 0.8, k1 = 1e5, k2 = k1 / (e * e);
  const WaltonLaw::Coeffs c{k1, k2};
  WaltonLaw::State s{};
  auto go = [&](double from, double to) {
    for (int k = 1; k <= 40; ++k) WaltonLaw::advance(c, s, from + (to - from) * k / 40);
  };
  go(0, 1e-4);
  const double E = s.ledger.work_in;
  go(1e-4, 0.8e-4);
  go(0.8e-4, 1e-4);  // elastic: back on the same line
  BOOST_CHECK_CLOSE_FRACTION(s.ledger.work_in - s.ledger.work_returned, E, 1e-12);
  BOOST_CHECK_CLOSE_FRACTION(s.ledger.dissipated(), E - 0.5 * s.phi * s.phi / k2, 1e-12);
  BOOST_CHECK(s.branch == Branch::reloading || s.branch == Branch::loading);
  go(1e-4, 0.0);
  BOOST_CHECK_CLOSE_FRACTION(s.ledger.dissipated() / E, 1 - e * e, 1e-12);
  const double plastic = 1e-4 * (1 - k1 / k2);
  BOOST_CHECK(s.branch == Branch::force_free);
  go(0.0, plastic * 0.999);
  BOOST_CHECK_EQUAL(s.phi, 0.0);  // no force until the plastic overlap
  go(plastic * 0.999, plastic * 1.5);
  BOOST_CHECK_CLOSE_FRACTION(s.phi, k2 * plastic * 0.5, 1e-9);
}

// Viscoelastic law on a smooth prescribed overlap xi = A (1 - cos w t), back at zero (a closed
// cycle) every period: the ledger's dissipation is the dashpot's integral of c xi'^2 dt =
// c A^2 w^2 T over two periods T. The ledger is a trapezoid in (xi, phi) on samples h apart,
// whose relative error on this path is O((w h)^2); (w h)^2 bounds it with margin.
BOOST_AUTO_TEST_CASE(viscoelastic_ledger_is_dashpot_work) {
  const Viscoelastic::Params p = Viscoelastic::Params::calibrate(ContactSpec{0.7, 0.7, 1e-3});
  const double m = 0.01, T = 1e-3, w = 2 * pi / T, A = 1e-5, h = T / 2000;
  Viscoelastic::NormalState s{};
  for (int k = 0; k <= 4000; ++k) {
    const double t = k * h;
    Viscoelastic::normal_force(p, s, NormalGeometry{A * (1 - std::cos(w * t)), A * w * std::sin(w * t), m});
  }
  const double exact = p.cn * m * A * A * w * w * T;
  BOOST_CHECK_CLOSE_FRACTION(s.ledger.dissipated(), exact, (w * h) * (w * h));
  BOOST_CHECK_LE(s.ledger.work_returned, s.ledger.work_in);
  BOOST_CHECK_EQUAL(s.reversals, 3);
}

// --- tangential springs (models/scalar_tangential.hpp) -------------------------------------

BOOST_AUTO_TEST_CASE(sliding_cuts_the_spring_to_the_coulomb_force) {
  const WaltonLaw::Coeffs c{1e5, 2e5};
  WaltonLaw::State s{};
  TangentialGeometry g;
  const double limit = 3.0;  // mu phi_n
  for (int k = 1; k <= 100; ++k) {
    const Vec3 inc(1e-6, 0.5e-6, 0);
    g.increment = inc;
    g.overlap += inc;
    const Vec3 f = ScalarTangential<WaltonLaw>::force(c, s, g, limit);
    BOOST_REQUIRE_LE(f.norm(), limit * (1 + 1e-12));
    if (k * 1.118e-6 * c.k1 > limit * 1.01) {  // well past the limit: sliding
      BOOST_CHECK(s.branch == Branch::sliding);
      BOOST_CHECK_CLOSE_FRACTION(g.overlap.norm(), limit / c.k1, 1e-12);
      BOOST_CHECK_CLOSE_FRACTION(f.norm(), limit, 1e-12);
      BOOST_CHECK_SMALL((f.normalized() - g.overlap.normalized()).norm(), 1e-12);
    }
  }
  // The friction work is dissipated: what is stored is only the cut spring.
  BOOST_CHECK_CLOSE_FRACTION(s.ledger.stored, 0.5 * limit * limit / c.k2, 1e-12);
  BOOST_CHECK_GT(s.ledger.dissipated(), 0.0);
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
