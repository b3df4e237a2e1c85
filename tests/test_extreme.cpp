// The matrix of extreme cases of issue 8 ("Stability on stiff and extreme cases"), for every
// model: e_n from 0.001 to 1, the time step at and just beyond its limit, the paper's alpha at and
// next to its bound, impacts reaching 20 % overlap, a bead on a plane for 1e7 steps. Each run
// must stay finite and create no energy beyond a stated tolerance, or be refused with a message
// naming the option. Covered elsewhere, not repeated here (tests/test_stability.cpp): each
// model's critical step against its measured onset, mass ratios to 1e6 with a wall, the
// 1000-bead column at l_i = 0; the column's --dt refusal and --allow-large-dt through the
// binaries (tests/test_stability_cli.sh).
//
// `--run_test=stability_limits` (disabled by default) is the measurement behind the README's
// "Stability" table: per model, the largest t_c/dt each scene survives and what goes wrong beyond.
#define BOOST_TEST_MODULE extreme
#include <boost/test/unit_test.hpp>

#include <fcntl.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <map>
#include <iostream>
#include <sstream>

#include "cases/bead_on_plane/bead_on_plane.hpp"
#include "cases/collision/collision.hpp"
#include "cases/column/column.hpp"
#include "models/pournin.hpp"
#include "models/viscoelastic.hpp"
#include "models/walton.hpp"
#include "src/cli.hpp"

using namespace dem;

namespace {

using Models = std::tuple<Viscoelastic, Walton, Pournin>;

// What a block of code writes to stderr (the time-step warning is an fprintf there).
template <class F>
std::string stderr_of(F&& f) {
  std::fflush(stderr);
  char name[] = "/tmp/dem_extreme_XXXXXX";
  const int fd = mkstemp(name), saved = dup(2);
  dup2(fd, 2);
  try {
    f();
  } catch (...) {
    std::fflush(stderr);
    dup2(saved, 2);
    close(saved);
    close(fd);
    unlink(name);
    throw;
  }
  std::fflush(stderr);
  std::cerr.flush();
  dup2(saved, 2);
  close(saved);
  close(fd);
  std::ifstream in(name);
  std::stringstream s;
  s << in.rdbuf();
  unlink(name);
  return s.str();
}

// The message of the ParameterError that f throws ("" if none).
template <class F>
std::string refusal(F&& f) {
  try {
    f();
  } catch (const ParameterError& e) {
    return e.what();
  }
  return "";
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// A head-on collision of two grains, e_t = e_n and alpha_t = alpha (at 0 degrees the tangential
// direction is idle; the same targets keep it from setting a smaller step than the normal one).
collision::Config head_on(double e, double alpha_frac = 0.5) {
  collision::Config c;
  c.spec = ContactSpec{e, e, 1e-4, 0.5, alpha_frac * e * e};
  c.spec.alpha_t = c.spec.alpha;
  c.speed = 0.2;
  return c;
}

template <class Model>
double allowed_step(const ContactSpec& s) {
  return allowed_time_step(Model::critical_time_step(Model::Params::calibrate(s), true));
}

// Worst over 16 positions of first touch (golden-ratio sequence, as in test_collision): the
// lowest and the highest e_n, every result finite.
struct Spread {
  double lo = 1e300, hi = -1e300;
  bool finite = true;
};
template <class Model, class Integrator = VelocityVerlet>
Spread restitution_spread(collision::Config c, int phases = 16) {
  Spread s;
  for (int j = 0; j < phases; ++j) {
    c.touch_phase = std::fmod(0.5 + 0.6180339887 * j, 1.0);
    const auto r = collision::run<Model, Integrator>(c);
    s.finite = s.finite && std::isfinite(r.e_n) && std::isfinite(r.t_c) && std::isfinite(r.normal.dissipated());
    s.lo = std::min(s.lo, r.e_n);
    s.hi = std::max(s.hi, r.e_n);
  }
  return s;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// e_n = 0.001 .. 1 at the largest allowed step, worst over 16 event phases (4 where t_c/dt >
// 1000: Walton's and the paper's model at e_n <= 0.01, whose steps are set by their stiff
// unloading, k1/e^2 and the single-contact 2a, and whose contacts last 637 and 354 t_c at
// e_n = 0.001: the reversal's position in its step varies from run to run anyway), with both
// policies. Tolerances on the relative error |e_n(measured) - e_n| / e_n, h = dt/t_c:
//  - viscoelastic, velocity Verlet, analytic: each dashpot jump (touch at v, release at e v) is
//    applied up to dt/2 off, a velocity error of up to (c/m) v dt/2 = -ln(e) v h; the one at
//    touch reaches the end scaled by e like the whole motion (linear), so e_n is off by at most
//    -2 ln(e) e h, a relative error of -2 ln(e) h, plus (pi h)^2/2 for the rest
//    (test_collision.cpp, `continuous`). Measured 0.22
//    (e = 1) to 0.78 (e = 0.01) of it: 9.6 % at e = 0.001, 0.99 % at e = 1 (the allowed step
//    resolves the contact, not its restitution: README, "Accuracy");
//  - viscoelastic, event policy: no first-order jumps left; we require half the Verlet bound
//    (measured at most 0.36 of it, at e = 0.001: 5.1 %);
//  - Walton and the paper's model, velocity Verlet: 1.2 %, allowed_step_error's bound (its
//    measured 1.0 % over e_n = 0.1 .. 1); measured here up to 1.10 % (e_n = 0.99), 0.90 % at 0.001;
//  - event policy: the paper's model 1.5 % (measured 1.18 %, e_n = 0.9); Walton 4 %: at e_n = 0.9
//    it measures 3.15 % (0.22 % with Verlet): its force ends at the plastic overlap 0.07 t_c, less
//    than a step, before the grains part, and the policy's release correction extrapolates the last
//    force over the rest of that step as if it acted until they part;
// and e_n <= 1 + tol (no energy created); at e = 1 the kinetic energy kept, e_n^2, within
// 1 +- 2 tol. The clamped viscoelastic dashpot (--tensile clamp-calibrated) cannot restitute less
// than exp(-2): refused below, naming --e-n and the bound.
template <class Model, class Integrator>
double restitution_matrix(const char* policy, double e) {
  constexpr bool visco = std::is_same_v<Model, Viscoelastic>, verlet = std::is_same_v<Integrator, VelocityVerlet>;
  collision::Config c = head_on(e);
  c.dt = allowed_step<Model>(c.spec);
  const double h = c.dt / c.spec.t_c;
  const Spread s = restitution_spread<Model, Integrator>(c, h < 1e-3 ? 4 : 16);
  const double err = std::max(s.hi - e, e - s.lo) / e, jumps = -2 * std::log(e) * h + 0.5 * (pi * h) * (pi * h);
  double tol = 0.012;
  if constexpr (visco) tol = verlet ? jumps : 0.5 * jumps;
  else if constexpr (!verlet) tol = std::is_same_v<Model, Walton> ? 0.04 : 0.015;
  BOOST_TEST_MESSAGE(Model::name << " " << policy << " e_n = " << e << ": t_c/dt = " << 1 / h << ", e_n in [" << s.lo << ", "
                                 << s.hi << "], relative error " << err << ", tolerance " << tol);
  BOOST_TEST_INFO(Model::name << " " << policy << " e_n = " << e);
  BOOST_CHECK(s.finite);
  BOOST_CHECK_LE(err, tol);
  BOOST_CHECK_LE(s.hi, 1.0 + tol);
  if (e == 1.0) {
    BOOST_CHECK_LE(s.hi * s.hi, 1.0 + 2 * tol);
    BOOST_CHECK_GE(s.lo * s.lo, 1.0 - 2 * tol);
  }
  return err;
}

BOOST_AUTO_TEST_CASE_TEMPLATE(restitution_from_0001_to_1, Model, Models) {
  for (double e : {0.001, 0.01, 0.1, 0.5, 0.9, 0.99, 1.0}) {
    restitution_matrix<Model, VelocityVerlet>("verlet", e);
    restitution_matrix<Model, EventVerlet>("event", e);
  }
  if constexpr (std::is_same_v<Model, Viscoelastic>)
    for (double e : {0.001, 0.01, 0.1, 0.135}) {
      ContactSpec s = head_on(e).spec;
      s.tensile = Tensile::clamp_calibrated;
      const std::string m = refusal([&] { Viscoelastic::Params::calibrate(s); });
      BOOST_TEST_INFO("clamp-calibrated e_n = " << e << ": " << m);
      BOOST_CHECK(m.rfind("--e-n = ", 0) == 0);
      BOOST_CHECK(contains(m, "is out of range: allowed e_n > exp(-2) = 0.135335 with --tensile clamp-calibrated"));
    }
}

// ---------------------------------------------------------------------------------------------
// The time step at its limit and just beyond (the collision case, one contact: 0.15 of each
// model's critical step, t_c/dt = 11.2 / 11.1 / 11.8 at e = 0.9, 10.47 for all at e = 1): at the
// limit it is accepted without a word and the run is finite (its restitution is checked above);
// a relative 1e-6 beyond it is refused with the one-line --dt message giving the allowed step;
// with allow_large_dt (--allow-large-dt) that step runs, finite, with one warning line giving
// the factor; so does one at 0.9 of the linear limit (6 times the allowed step), where a single
// collision still ends finite (its energy is not checked: that is what the limit is for).
BOOST_AUTO_TEST_CASE_TEMPLATE(time_step_at_and_beyond_the_limit, Model, Models) {
  for (double e : {0.9, 1.0}) {
    collision::Config c = head_on(e);
    const double crit = Model::critical_time_step(Model::Params::calibrate(c.spec), true), allowed = allowed_time_step(crit);
    BOOST_TEST_INFO(Model::name << " e = " << e);
    collision::Result r;
    c.dt = allowed;
    BOOST_CHECK_EQUAL(stderr_of([&] { r = collision::run<Model>(c); }), "");
    BOOST_CHECK(std::isfinite(r.e_n) && std::isfinite(r.t_c) && r.e_n > 0 && r.e_n < 1.05);
    c.dt = allowed * (1 + 1e-6);
    const std::string m = refusal([&] { collision::run<Model>(c); });
    BOOST_TEST_INFO(m);
    BOOST_CHECK(m.rfind("--dt = ", 0) == 0);
    BOOST_CHECK(contains(m, " is out of range: allowed 0 < dt <= " + fmt(allowed) + " s (omega dt <= 0.3 on the stiffest branch"));
    BOOST_CHECK(contains(m, "the linear stability limit is " + fmt(crit) + " s)"));
    c.allow_large_dt = true;
    for (double f : {1 + 1e-6, 0.9 / resolved_fraction}) {
      c.dt = f * allowed;
      const std::string w = stderr_of([&] { r = collision::run<Model>(c); });
      BOOST_TEST_INFO(w);
      BOOST_CHECK_EQUAL(std::count(w.begin(), w.end(), '\n'), 1);
      BOOST_CHECK(w.rfind("warning: --dt = " + fmt(c.dt) + " is " + (f < 2 ? "1" : "6") + " times the allowed step " + fmt(allowed), 0) == 0);
      BOOST_CHECK(contains(w, "running anyway (--allow-large-dt)"));
      BOOST_CHECK(std::isfinite(r.e_n) && std::isfinite(r.t_c) && std::isfinite(r.normal.dissipated()));
    }
  }
}

// ---------------------------------------------------------------------------------------------
// The paper's alpha (models/pournin.hpp, README "The bound on alpha"): 0 < alpha <= e_n^2, the
// upper end included (2a then is a vertical drop). Refused: 0, below 0, the next double above
// e_n^2 and e_n^2 (1 + 1e-6), for --alpha and for --alpha-t, each with the one-line message
// naming the option and the range. Run at the largest allowed step, e_n = 0.9, 0.5, 0.1: at the
// bound, next to it (e_n^2 (1 - 1e-6), where 2a is 1e6 .. 1e8 times k(1) and the step follows it,
// and e_n^2 (1 - 1e-3)) and next to 0 (1e-6 e_n^2, a 2b a million times softer than k(1)): finite,
// e_n within 1.2 % (allowed_step_error's bound for the paper's model, measured here at most
// 0.98 %, at alpha = e_n^2), and no energy created: the model's own ledger dissipates 1 - e_n^2 of the work
// brought (Eqs. 26-27, to 1e-9: the path's areas, whatever the step) and never less than 0.
BOOST_AUTO_TEST_CASE(pournin_alpha_at_and_next_to_its_bound) {
  for (double e : {0.9, 0.5, 0.1}) {
    const double e2 = e * e;
    for (double a : {0.0, -0.1, std::nextafter(e2, 2.0), e2 * (1 + 1e-6)})
      for (bool tangential : {false, true}) {
        ContactSpec s = head_on(e).spec;
        (tangential ? s.alpha_t : s.alpha) = a;
        const std::string m = refusal([&] { Pournin::Params::calibrate(s); });
        BOOST_TEST_INFO("e = " << e << ", alpha" << (tangential ? "_t" : "") << " = " << a << ": " << m);
        BOOST_CHECK(m.rfind(tangential ? "--alpha-t = " : "--alpha = ", 0) == 0);
        BOOST_CHECK(contains(m, tangential ? " is out of range: allowed 0 < alpha_t <= e_t^2 = " + fmt(e2)
                                           : " is out of range: allowed 0 < alpha <= e_n^2 = " + fmt(e2)));
      }
    for (double frac : {1.0, 1 - 1e-6, 1 - 1e-3, 1e-6}) {
      collision::Config c = head_on(e, frac);
      c.dt = allowed_step<Pournin>(c.spec);
      double worst = 0;
      const int phases = c.spec.t_c / c.dt > 1000 ? 4 : 16;
      for (int j = 0; j < phases; ++j) {
        c.touch_phase = std::fmod(0.5 + 0.6180339887 * j, 1.0);
        const auto r = collision::run<Pournin>(c);
        BOOST_TEST_INFO("e = " << e << ", alpha = " << frac << " e^2, phase " << c.touch_phase);
        BOOST_CHECK(std::isfinite(r.e_n) && std::isfinite(r.t_c) && std::isfinite(r.normal.dissipated()));
        BOOST_CHECK_CLOSE_FRACTION(r.normal.dissipated(), (1 - e2) * r.normal.work_in, 1e-9);
        BOOST_CHECK_GE(r.normal.dissipated(), 0.0);
        worst = std::max(worst, std::abs(r.e_n - e) / e);
      }
      BOOST_TEST_MESSAGE("pournin e = " << e << ", alpha = " << frac << " e^2: t_c/dt = " << c.spec.t_c / c.dt
                                        << ", worst relative e_n error " << worst);
      BOOST_TEST_INFO("e = " << e << ", alpha = " << frac << " e^2");
      BOOST_CHECK_LE(worst, 0.012);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Impacts reaching 20 % overlap stop the run (Simulator::check_contact, deepest_overlap): the
// sampled overlap of these laws scales with the impact speed exactly (each law is homogeneous of
// degree 1 in (overlap, force), the scene's positions are those of speed x time), so a run at
// 0.2 m/s (largest overlap ~1e-3 R) gives the speed at which the largest sampled overlap is 0.2 R.
// 1 % below it the run ends normally, its largest overlap 0.198 R; 1 % above it stops with a
// RunFailure naming the grains, the overlap and the 20 %; through the cases' cli::run the same
// failure is one line on stderr and exit status 3 (the binaries: test_cli.sh, test_robust.cpp).
BOOST_AUTO_TEST_CASE_TEMPLATE(impacts_beyond_20_percent_overlap_stop, Model, Models) {
  for (bool wall : {false, true}) {
    collision::Config c = head_on(0.9);
    c.wall = wall;
    c.dt = allowed_step<Model>(c.spec);
    const double R = c.radius, edge = c.speed * 0.2 * R / collision::run<Model>(c).max_overlap;  // 0.2: issue 8's, not the engine's constant
    BOOST_TEST_INFO(Model::name << (wall ? " wall" : " pair") << ", 20 % reached at " << edge << " m/s");
    c.speed = 0.99 * edge;
    const auto below = collision::run<Model>(c);
    BOOST_CHECK_CLOSE_FRACTION(below.max_overlap, 0.99 * 0.2 * R, 1e-6);
    BOOST_CHECK(std::isfinite(below.e_n) && below.e_n > 0 && below.e_n < 1);
    c.speed = 1.01 * edge;
    std::string why;
    try {
      collision::run<Model>(c);
    } catch (const RunFailure& f) {
      why = f.what();
    }
    BOOST_TEST_INFO(why);
    BOOST_CHECK(why.rfind("at step ", 0) == 0);
    BOOST_CHECK(contains(why, wall ? " grain 0 and wall 0 overlap by " : " grain 0 and grain 1 overlap by "));
    BOOST_CHECK(contains(why, " m, more than 20 % of the smaller radius ("));
    BOOST_CHECK(contains(why, "the grains go through each other (contact too soft for this impact: shorter --t-c or lower speed)"));
    int status = 0;
    const std::string err = stderr_of([&] { status = cli::run([&] { collision::run<Model>(c); return 0; }); });
    BOOST_CHECK_EQUAL(status, 3);
    BOOST_CHECK_EQUAL(err, "error: " + why + "\n");
  }
}

// ---------------------------------------------------------------------------------------------
// A bead on a plane (cases/bead_on_plane, Fig. 6: released at rest, tangent to the plane, e_n =
// 0.9, alpha = 0.5) for 1e7 steps at the largest allowed step (omega dt = 0.3 on the stiffest
// branch), 1.8e4 .. 1.8e5 t_c. Mechanical energy E = KE + the contact's stored energy (its
// ledger) + m g (z - z0): 0 at release, never above it beyond velocity Verlet's bounded energy
// error; on a linear branch the sampled energy oscillates about a conserved one by (omega dt)^2/4
// of the oscillation's energy (~ m g xi_1, xi_1 = 2 m g / k(1) the first loading's depth), so we
// allow (omega dt)^2 m g xi_1 at any time, and no drift: E's largest value over the last tenth
// within tol/100 of its largest over the second tenth. Measured, in units of that tol: E at most
// -5.6 (viscoelastic, settled), -2.1 (Walton), -1.44 (the paper's model) after the first steps;
// the drift 0 (viscoelastic, Walton: -8e-7) and +4.2e-3 for the paper's model, whose undamped
// cycle gains 5.2e-4 tol (4.7e-5 m g xi_1) per million steps, steadily: a slow energy creation of
// its sampled reversals, 5e-4 m g xi_1 over the 1e7 steps at the allowed step. What the bead does:
//  - viscoelastic: settles at m g / k (to 1e-9), still over the last tenth;
//  - Walton: never settles, oscillates on its elastic line between xi_1 - 2 m g / k2 and xi_1;
//  - the paper's model: never settles, its undamped cycle between xi_P and xi_1
//    (tests/test_bead_on_plane.cpp); both within xi_1 (omega dt)^2, the sampled reversal.
// The integrator's own ledger (gravity's work = KE + work on the contact) closes to 1e-13 of
// m g xi over the 1e7 steps (round-off; we allow 1e-6).
BOOST_AUTO_TEST_CASE_TEMPLATE(bead_on_a_plane_for_1e7_steps, Model, Models) {
  bead_on_plane::Config cfg;
  const auto p = Model::Params::calibrate(cfg.spec, false);
  cfg.dt = allowed_time_step(Model::critical_time_step(p, false));
  const long N = 10'000'000;
  cfg.duration = (N - 0.5) * cfg.dt;
  cfg.sample_every = 1 << 20;
  const double m = cfg.mass, g = cfg.g, mg = m * g, z0 = cfg.radius;
  double k1 = 0, k_top = 0;  // k(1) and the elastic line's (Walton)
  if constexpr (requires { p.kn; }) k1 = k_top = p.kn * m; else { k1 = p.k1n * m; k_top = k1; }
  if constexpr (requires { p.k2n; }) k_top = p.k2n * m;
  const double xi1 = std::is_same_v<Model, Viscoelastic> ? mg / k1 : 2 * mg / k1, w_dt = 0.3;
  const double tol = w_dt * w_dt * mg * xi1;
  double e_max = -1e300, e_early = -1e300, e_late = -1e300, lo = 1e300, hi = -1e300;
  const auto r = bead_on_plane::run<Model>(cfg, [&](const auto& sim) {
    const auto& cs = sim.wall_contacts();
    const double xi = cs.empty() ? 0.0 : cs[0].overlap;
    const double E = sim.kinetic_energy() + (cs.empty() ? 0.0 : cs[0].normal.ledger.stored) + mg * (sim.particles.x[0].z() - z0);
    if (sim.steps > 0) e_max = std::max(e_max, E);
    if (sim.steps >= N / 10 && sim.steps < N / 5) e_early = std::max(e_early, E);
    if (sim.steps >= N - N / 10) {
      e_late = std::max(e_late, E);
      lo = std::min(lo, xi);
      hi = std::max(hi, xi);
    }
  });
  BOOST_TEST_MESSAGE(Model::name << ": t_c/dt = " << cfg.spec.t_c / cfg.dt << ", " << r.steps << " steps; largest E " << e_max / tol
                                 << " tol, late - early " << (e_late - e_early) / tol << " tol; late overlaps " << lo / xi1 << " .. "
                                 << hi / xi1 << " xi_1; balance " << r.energy_balance_error);
  BOOST_CHECK_EQUAL(r.steps, N);
  BOOST_CHECK(std::isfinite(e_max) && std::isfinite(r.final_overlap));
  BOOST_CHECK_LE(e_max, tol);
  BOOST_CHECK_LE(e_late, e_early + 0.01 * tol);
  BOOST_CHECK_SMALL(r.energy_balance_error, 1e-6);
  if constexpr (std::is_same_v<Model, Viscoelastic>) {
    BOOST_CHECK(r.settled);
    const double ulps = 16 * std::numeric_limits<double>::epsilon() * z0;  // the overlap, 1e-8 m, is a difference of positions ~z0
    BOOST_CHECK_SMALL(r.final_overlap - mg / k1, ulps);
    BOOST_CHECK_LE(hi - lo, ulps);
  } else {
    double bottom = xi1 - 2 * mg / k_top;  // Walton's elastic line at zero force
    if constexpr (std::is_same_v<Model, Pournin>) bottom = xi1 * (1 - std::sqrt(1 - 4 * 0.5 * (1 - 0.81))) / (2 * 0.5);  // xi_P
    BOOST_CHECK(!r.settled);
    BOOST_CHECK_SMALL(hi - xi1, xi1 * w_dt * w_dt);
    BOOST_CHECK_SMALL(lo - bottom, xi1 * w_dt * w_dt);
  }
}

// ---------------------------------------------------------------------------------------------
// Measurement, not a check (disabled by default): the README's "Stability" table.
//   build/bin/test_extreme --run_test=stability_limits
// Per model and scene, t_c/dt scanned from 20 down to 1 in steps of 5 % (beyond the limit: the
// scene APIs without the check, the cases with allow_large_dt); prints every point and, per scene,
// the largest step (smallest t_c/dt) before the first failure and what fails there:
//  - bead: the bead on a plane at rest (e_n = 0.9, alpha = 0.5, a contact that never opens),
//    1e5 steps: fails if E (as in bead_on_a_plane_for_1e7_steps) rises by more than 1e-3 m g xi_1
//    between the second and the last quarter, or ever exceeds its release value by 1e-2 m g xi_1;
//  - collision: one head-on collision, worst of 16 event phases: at e_n = 0.9 fails if e_n is off
//    by more than 5 %; elastic (e_n = 1, where every model is the same linear spring) if it
//    creates more than 5 % of the kinetic energy (e_n^2 > 1.05);
//  - column: the 10-bead column at l_i = 0: at e_n = 0.9 fails if epsilon is off its value at
//    t_c/dt = 400 by more than 5 %; elastic if epsilon > 1.01 (energy created); either if the run
//    stops (grains through each other);
// each of the last two with velocity Verlet and with the event policy (the cases' default).
namespace {

struct Outcome {
  bool ok = true;
  double value = 0;
  std::string what;
};

std::string short_failure(const std::string& m) {
  if (contains(m, "go through each other")) return contains(m, "turned by") ? "grains through each other (normal turned > 45 deg)"
                                                                             : "grains through each other (overlap > 20 % R)";
  if (contains(m, "non-finite")) return "non-finite state";
  return m.substr(0, 60);
}

template <class F>
std::string scan(const std::string& model, const std::string& scene, F&& f) {
  double last_ok = 0;
  std::ostringstream row;
  for (int k = 0;; ++k) {
    const double N = 20 / std::pow(1.05, k);
    if (N < 1.0) break;
    Outcome o;
    try {
      o = f(N);
    } catch (const std::exception& e) {
      o = {false, std::numeric_limits<double>::quiet_NaN(), short_failure(e.what())};
    }
    std::cout << model << " " << scene << " t_c/dt = " << N << ": " << (o.ok ? "ok " : "FAIL ") << o.value << " " << o.what << "\n";
    if (!o.ok) {
      row << "| " << scene << " | " << fmt(last_ok) << " | " << fmt(N) << ": " << o.what << " |";
      return row.str();
    }
    last_ok = N;
  }
  row << "| " << scene << " | < 1 | none down to t_c/dt = 1 |";
  return row.str();
}

template <class Model>
Outcome bead_at(double N) {
  bead_on_plane::Config cfg;
  const auto p = Model::Params::calibrate(cfg.spec, false);
  Simulator<Model, bead_on_plane::Scene> sim(p, cfg.spec.t_c / N);
  sim.gravity = Vec3(0, 0, -cfg.g);
  sim.walls.push_back(Wall{Vec3::Zero(), Vec3::UnitZ(), 3 * cfg.radius});
  sim.particles.add(Vec3(0, 0, cfg.radius), cfg.radius, cfg.mass);
  const double mg = cfg.mass * cfg.g;
  double kk = 0;
  if constexpr (requires { p.kn; }) kk = p.kn * cfg.mass; else kk = p.k1n * cfg.mass;
  const double scale = mg * 2 * mg / kk;  // m g xi_1
  const long steps = 100000;
  double early = -1e300, late = -1e300, top = -1e300;
  for (long s = 1; s <= steps; ++s) {
    sim.step();
    const auto& cs = sim.wall_contacts();
    const double E = sim.kinetic_energy() + (cs.empty() ? 0.0 : cs[0].normal.ledger.stored) + mg * (sim.particles.x[0].z() - cfg.radius);
    if (!std::isfinite(E)) return {false, E, "non-finite state"};
    top = std::max(top, E);
    if (s >= steps / 4 && s < steps / 2) early = std::max(early, E);
    if (s >= steps - steps / 4) late = std::max(late, E);
    if (top > 1e-2 * scale) return {false, top / scale, "energy created: E = " + fmt(top / scale) + " m g xi_1 above release"};
  }
  if (late - early > 1e-2 * scale) return {false, (late - early) / scale, "energy grows: " + fmt((late - early) / scale) + " m g xi_1 over 5e4 steps"};
  return {true, (late - early) / scale, ""};
}

template <class Model, class Integrator>
Outcome collision_at(double N, double e) {
  collision::Config c = head_on(e);
  c.dt = c.spec.t_c / N;
  c.allow_large_dt = true;
  const Spread s = restitution_spread<Model, Integrator>(c);
  if (!s.finite) return {false, s.hi, "non-finite"};
  const double err = std::max(s.hi - e, e - s.lo) / e;
  if (e == 1.0 && s.hi * s.hi > 1.05) return {false, s.hi * s.hi - 1, "energy created: +" + fmt(100 * (s.hi * s.hi - 1)) + " % in one collision"};
  if (e < 1.0 && err > 0.05) return {false, err, "e_n off by " + fmt(100 * err) + " % (" + fmt(s.lo) + " .. " + fmt(s.hi) + ")"};
  return {true, e == 1.0 ? s.hi * s.hi - 1 : err, ""};
}

template <class Model, class Integrator>
Outcome column_at(double N, double e) {
  column::Config c;
  c.spec = ContactSpec{e, e, 1e-4, 0.5, 0.5};
  c.allow_large_dt = true;
  static std::map<std::string, double> reference;  // epsilon at t_c/dt = 400
  const std::string key = std::string(Model::name) + Integrator::name + std::to_string(e);
  if (!reference.count(key)) {
    c.dt = c.spec.t_c / 400;
    reference[key] = column::run<Model, Integrator>(c).epsilon;
  }
  c.dt = c.spec.t_c / N;
  const auto r = column::run<Model, Integrator>(c);
  const double ref = reference[key], err = std::abs(r.epsilon - ref) / ref;
  if (!std::isfinite(r.epsilon)) return {false, r.epsilon, "non-finite"};
  if (e == 1.0 && r.epsilon > 1.01) return {false, r.epsilon, "energy created: epsilon = " + fmt(r.epsilon)};
  if (e < 1.0 && err > 0.05) return {false, err, "epsilon off by " + fmt(100 * err) + " % (" + fmt(r.epsilon) + " for " + fmt(ref) + ")"};
  return {true, e == 1.0 ? r.epsilon : err, ""};
}

template <class Model>
void stability_table() {
  std::vector<std::string> rows;
  std::string err = stderr_of([&] {  // the --allow-large-dt warnings
    rows.push_back(scan(Model::name, "bead on a plane, e_n = 0.9", bead_at<Model>));
    rows.push_back(scan(Model::name, "collision e_n = 0.9, verlet", [](double N) { return collision_at<Model, VelocityVerlet>(N, 0.9); }));
    rows.push_back(scan(Model::name, "collision e_n = 0.9, event", [](double N) { return collision_at<Model, EventVerlet>(N, 0.9); }));
    rows.push_back(scan(Model::name, "10-bead column e_n = 0.9, verlet", [](double N) { return column_at<Model, VelocityVerlet>(N, 0.9); }));
    rows.push_back(scan(Model::name, "10-bead column e_n = 0.9, event", [](double N) { return column_at<Model, EventVerlet>(N, 0.9); }));
    if constexpr (std::is_same_v<Model, Viscoelastic>) {  // at e_n = 1 every model is the same linear spring
      rows.push_back(scan("any model", "elastic collision, verlet", [](double N) { return collision_at<Model, VelocityVerlet>(N, 1.0); }));
      rows.push_back(scan("any model", "elastic collision, event", [](double N) { return collision_at<Model, EventVerlet>(N, 1.0); }));
      rows.push_back(scan("any model", "elastic 10-bead column, verlet", [](double N) { return column_at<Model, VelocityVerlet>(N, 1.0); }));
      rows.push_back(scan("any model", "elastic 10-bead column, event", [](double N) { return column_at<Model, EventVerlet>(N, 1.0); }));
    }
  });
  const auto p = Model::Params::calibrate(ContactSpec{0.9, 0.9, 1e-4, 0.5, 0.5}, false);
  std::cout << "\n" << Model::name << " (critical step at e_n = 0.9: t_c/dt = " << 1e-4 / Model::critical_time_step(p, false)
            << ", allowed " << 1e-4 / allowed_time_step(Model::critical_time_step(p, false)) << ")\n"
            << "| scene | largest stable step, t_c/dt | first failure |\n|---|---|---|\n";
  for (const auto& r : rows) std::cout << r << "\n";
  std::cout << "\n";
}

}  // namespace

BOOST_AUTO_TEST_CASE(stability_limits, *boost::unit_test::disabled()) {
  stability_table<Viscoelastic>();
  stability_table<Walton>();
  stability_table<Pournin>();
  BOOST_CHECK(true);
}
