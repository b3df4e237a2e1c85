// One bead under gravity on a plane (cases/bead_on_plane, Fig. 6), against what each model
// predicts (derivations in bead_on_plane.hpp and the README).
#define BOOST_TEST_MODULE bead_on_plane
#include <boost/test/unit_test.hpp>

#include "cases/bead_on_plane/bead_on_plane.hpp"
#include "models/pournin.hpp"
#include "models/viscoelastic.hpp"
#include "models/walton.hpp"

using namespace dem;

namespace {
const double m = 0.188, g = 9.81, mg = m * g, t_c = 1e-4, h = 1.0 / 200;

struct Late {
  double lo = 1e300, hi = -1e300;
};
Late late_range(const bead_on_plane::Result& r, double from, double to) {
  Late l;
  for (const auto& s : r.history)
    if (s.time >= from && s.time <= to) { l.lo = std::min(l.lo, s.overlap); l.hi = std::max(l.hi, s.overlap); }
  return l;
}
}  // namespace

// Viscoelastic: m xi'' + c xi' + k xi = m g from rest, never leaving the contact:
//   xi(t) = xi_eq [1 - exp(-b t)(cos w t + (b/w) sin w t)],  xi_eq = mg/k, b = c/2m.
// Velocity Verlet's phase error (w dt)^2/24 per radian, times the amplitude xi_eq exp(-b t),
// peaks below xi_eq (w dt)^2 / (24 e b/w) < 0.5 xi_eq (w dt)^2 here; we allow xi_eq (w dt)^2.
BOOST_AUTO_TEST_CASE(viscoelastic_settles_on_the_damped_solution) {
  bead_on_plane::Config cfg;
  const auto r = bead_on_plane::run<Viscoelastic>(cfg);
  const auto p = Viscoelastic::Params::calibrate(cfg.spec, false);
  const double k = p.kn * m, b = p.cn / 2, w = std::sqrt(p.kn - b * b), xi_eq = mg / k;
  double worst = 0;
  for (const auto& s : r.history) {
    const double exact = xi_eq * (1 - std::exp(-b * s.time) * (std::cos(w * s.time) + b / w * std::sin(w * s.time)));
    worst = std::max(worst, std::abs(s.overlap - exact));
  }
  BOOST_CHECK_LE(worst, xi_eq * (w * h * t_c) * (w * h * t_c));
  BOOST_CHECK(r.settled);
  BOOST_CHECK_CLOSE_FRACTION(r.final_overlap, xi_eq, 1e-9);
  BOOST_CHECK_CLOSE_FRACTION(r.final_force_over_weight, 1.0, 1e-9);
  // No drift: the overlap is still over the whole last 10% of a run of 500 t_c.
  BOOST_CHECK_LE(r.late_overlap_range, 1e-9 * xi_eq);
  BOOST_CHECK_SMALL(r.energy_balance_error, 1e-8);
}

// Walton: loading along k1 to xi_1 = 2mg/k1, where the force is 2mg; the elastic line of
// slope k2 through it carries the bead up to xi_1 - 2mg/k2, where the force is zero, and back:
// an undamped oscillation that never ends. The sampled reversal is off the true maximum by up
// to (w dt)^2 xi_1 / 2, w^2 = k2/m; we allow (w dt)^2 xi_1.
BOOST_AUTO_TEST_CASE(walton_never_settles) {
  bead_on_plane::Config cfg;
  const auto r = bead_on_plane::run<Walton>(cfg);
  const auto p = Walton::Params::calibrate(cfg.spec, false);
  const double k1 = p.k1n * m, k2 = p.k2n * m, xi1 = 2 * mg / k1, w_dt = std::sqrt(p.k2n) * h * t_c;
  const double tol = xi1 * w_dt * w_dt;
  BOOST_CHECK(!r.settled);
  const Late early = late_range(r, 0.1 * cfg.duration, 0.2 * cfg.duration);
  const Late late = late_range(r, 0.9 * cfg.duration, cfg.duration);
  for (const Late& l : {early, late}) {
    BOOST_CHECK_SMALL(l.hi - xi1, tol);
    BOOST_CHECK_SMALL(l.lo - (xi1 - 2 * mg / k2), tol);
  }
  BOOST_CHECK_GT(r.late_force_range, 2.0 * (1 - w_dt * w_dt));  // still 0 .. 2 mg
  BOOST_CHECK_SMALL(r.energy_balance_error, 1e-8);
}

// The paper's model does not settle either. After the first rebound the bead reverses at P on
// 2b and reloads at k(1); if it comes back to the first maximum xi_1, Eq. (27) puts the next
// knee exactly at P (k2a = k1): the unloading retraces the reloading line and nothing is
// dissipated, for ever. At alpha = 1/2 it does come back to xi_1 (from P at rest, force
// alpha k1 xi_P, the reload turns at 2mg/k1 + (1 - 2 alpha) xi_P), and the cycle is
//   xi_P = xi_1 [1 - sqrt(1 - 4 alpha (1 - e^2))] / (2 alpha)  <->  xi_1 = 2mg/k1.
BOOST_AUTO_TEST_CASE(pournin_bead_falls_into_an_undamped_cycle) {
  bead_on_plane::Config cfg;  // e_n = 0.9, alpha = 0.5
  const auto r = bead_on_plane::run<Pournin>(cfg);
  const auto p = Pournin::Params::calibrate(cfg.spec, false);
  const double k1 = p.k1n * m, xi1 = 2 * mg / k1, a = 0.5, e2 = 0.81;
  const double xiP = xi1 * (1 - std::sqrt(1 - 4 * a * (1 - e2))) / (2 * a);
  const double w_dt = std::sqrt(p.k1n * Pournin::single_contact_k2a_ratio(a, e2)) * h * t_c;
  BOOST_CHECK(!r.settled);
  BOOST_CHECK_EQUAL(r.clamped, 0);  // Eqs. (26)-(27) as printed, no fallback involved
  for (double from : {0.1, 0.5, 0.9}) {
    const Late l = late_range(r, from * cfg.duration, (from + 0.1) * cfg.duration);
    BOOST_TEST_INFO("window from " << from);
    BOOST_CHECK_SMALL(l.hi - xi1, xi1 * w_dt * w_dt);
    BOOST_CHECK_SMALL(l.lo - xiP, xi1 * w_dt * w_dt);
  }
  BOOST_CHECK_SMALL(r.energy_balance_error, 1e-8);
}

// Fig. 6's two values: alpha = 0.9 is outside the bound at e_n = 0.9 and refused; at e_n = 0.95
// both 0.5 and 0.9 run, and neither settles (the larger alpha oscillates less).
BOOST_AUTO_TEST_CASE(fig6_alphas) {
  bead_on_plane::Config cfg;
  cfg.spec.alpha = 0.9;
  BOOST_CHECK_THROW(bead_on_plane::run<Pournin>(cfg), ParameterError);
  cfg.spec.e_n = 0.95;
  const auto r9 = bead_on_plane::run<Pournin>(cfg);
  cfg.spec.alpha = 0.5;
  const auto r5 = bead_on_plane::run<Pournin>(cfg);
  BOOST_CHECK(!r5.settled && !r9.settled);
  BOOST_CHECK_LT(r9.late_force_range, r5.late_force_range);
}

// A bead dropped onto the plane from ten radii above it. The plane is not a candidate at the
// first build (it is farther than R + skin), and a scene whose pair list is fixed (NoPairs)
// must still rebuild its wall list as the bead falls: the bead comes back up at e_n times its
// impact speed. The step's restitution error is within 1.2 % at the largest allowed step
// (allowed_step_error in test_collision.cpp) and this step is a third of it; gravity during
// the contact changes the speed by g t_c / v = 7e-4. We allow 2 %.
BOOST_AUTO_TEST_CASE(bead_dropped_from_above_the_plane_bounces) {
  bead_on_plane::Config cfg;
  const auto p = Walton::Params::calibrate(cfg.spec, false);
  const double dt = 0.05 * Walton::critical_time_step(p, false);  // a third of the allowed step
  Simulator<Walton, bead_on_plane::Scene> sim(p, dt);
  const double R = 0.01, gap = 10 * R, v_in = std::sqrt(2 * g * gap);
  sim.gravity = Vec3(0, 0, -g);
  sim.walls.push_back(Wall{});
  sim.particles.add(Vec3(0, 0, R + gap), R, m);
  double up = 0, lowest = 1e300;
  while (sim.time < 1.5 * std::sqrt(2 * gap / g)) {
    sim.step();
    up = std::max(up, sim.particles.v[0].z());
    lowest = std::min(lowest, sim.particles.x[0].z());
  }
  BOOST_CHECK_GT(lowest, 0.5 * R);
  BOOST_CHECK_CLOSE(up, cfg.spec.e_n * v_in, 2.0);
}
