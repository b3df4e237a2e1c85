// The single-contact experiment of Sec. III through the whole engine (cases/collision):
// measured e_n, e_t, t_c against the calibration targets, and their convergence with dt.
#define BOOST_TEST_MODULE collision
#include <boost/test/unit_test.hpp>

#include <iostream>

#include "cases/collision/collision.hpp"
#include "models/pournin.hpp"
#include "models/viscoelastic.hpp"
#include "models/walton.hpp"

using namespace dem;

namespace {

collision::Config config(double dt_over_tc, bool wall, double angle, double mu) {
  collision::Config c;
  c.spec.e_n = 0.9;
  c.spec.e_t = 0.7;  // <= e_n: Walton's tangential force then ends before its normal overlap
  c.spec.t_c = 1e-4;
  c.spec.mu = mu;
  c.spec.alpha = 0.5;
  c.spec.alpha_t = 0.4;  // <= e_t^2
  c.speed = 0.2;
  c.angle_deg = angle;
  c.wall = wall;
  c.dt = dt_over_tc * c.spec.t_c;
  return c;
}

// Tolerances, derived from the time step.
// (1) Velocity Verlet's error on a contact whose force is continuous in time is of order
//     (omega dt)^2, omega = pi/t_c: the phase error of a harmonic half-period is
//     (omega dt)^2/24, switching the contact on and off between samples adds errors of that
//     order. We allow (omega dt)^2/2.
// (2) The viscoelastic force is not continuous: the dashpot jumps from 0 to c v at first touch
//     and from c xi' to 0 at the end. Velocity Verlet applies the jump as if it happened at the
//     sample, up to dt/2 from where it happens: each jump changes the velocity by up to
//     (c/m) v dt/2. With c/m = -2 ln(e)/t_c this bounds the error of e by
//     -ln(e) (1 + e) dt/t_c: first order, with a coefficient that depends on where the events
//     fall between samples. t_c, measured on the free flights, stays second order.
double continuous(double h) { return 0.5 * (pi * h) * (pi * h); }
double with_jumps(double e, double h) { return -std::log(e) * (1 + e) * h + continuous(h); }

// Observed order on the error envelope. The hysteretic laws see the overlap only at the steps
// and take the reversal at the last sample before the maximum, so their O(dt^2) error depends
// on where the maximum falls between two samples; the dashpot jumps make the viscoelastic
// error depend on where first touch and separation fall. (With t_c/dt an integer both fall at
// the same place, their first-order errors cancel and the dashpot looks second order: it is
// not.) For each octave [h, 2h) we take the largest error over 16 step sizes, each with its own
// position of first touch (golden-ratio sequence), and fit the order of these envelopes by
// least squares over h = t_c/50 ... t_c/800.
template <class Quantity, class Bound>
void check_convergence(const std::string& what, double order, Bound bound, Quantity err) {
  std::vector<double> lh, le;
  std::cout << what << ": error envelope";
  for (double h : {1.0 / 50, 1.0 / 100, 1.0 / 200, 1.0 / 400, 1.0 / 800}) {
    double e = 0;
    for (int j = 0; j < 16; ++j) {
      const double hj = h * (1.0 + j / 16.0), phase = std::fmod(0.5 + 0.6180339887 * j, 1.0);
      const double ej = std::abs(err(hj, phase));
      BOOST_TEST_INFO(what << " at dt = t_c * " << hj << ", touch phase " << phase);
      BOOST_CHECK_LE(ej, bound(hj));
      e = std::max(e, ej);
    }
    lh.push_back(std::log(h));
    le.push_back(std::log(e));
    std::cout << " " << e;
  }
  const double n = lh.size();
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (std::size_t k = 0; k < lh.size(); ++k) {
    sx += lh[k]; sy += le[k]; sxx += lh[k] * lh[k]; sxy += lh[k] * le[k];
  }
  const double p = (n * sxy - sx * sy) / (n * sxx - sx * sx);
  std::cout << "  (observed order " << p << ")\n";
  BOOST_TEST_INFO(what << ": observed order " << p);
  BOOST_CHECK(std::abs(p - order) < 0.3);
}

collision::Config config(double dt_over_tc, double phase, bool wall, double angle, double mu) {
  collision::Config c = config(dt_over_tc, wall, angle, mu);
  c.touch_phase = phase;
  return c;
}

}  // namespace

using LinearModels = std::tuple<Viscoelastic, Walton>;

BOOST_AUTO_TEST_CASE_TEMPLATE(normal_restitution_and_duration, Model, LinearModels) {
  const std::string name = Model::name;
  const bool jumps = std::is_same_v<Model, Viscoelastic>;
  for (bool wall : {false, true}) {
    const std::string what = name + (wall ? " wall" : "");
    check_convergence(what + " e_n", jumps ? 1 : 2,
                      [&](double h) { return jumps ? with_jumps(0.9, h) : continuous(h); },
                      [&](double h, double ph) { return collision::run<Model>(config(h, ph, wall, 0, 0.5)).e_n - 0.9; });
    check_convergence(what + " t_c", 2, continuous, [&](double h, double ph) {
      return collision::run<Model>(config(h, ph, wall, 0, 0.5)).t_c / 1e-4 - 1.0;
    });
  }
}

// A sticky oblique impact on a wall: the wall keeps u_n fixed, so Eq. (20) holds exactly and
// e_t must come out as calibrated. Sticky means Eq. (7) without Coulomb (Sec. III): mu = inf
// for the viscoelastic model, whose normal force turns tensile at the end of the contact, where
// any finite mu would allow no tangential force. Walton's forces end together, a large mu
// never binds while they act and cuts the tangential spring once the normal force is gone.
BOOST_AUTO_TEST_CASE_TEMPLATE(tangential_restitution_sticky_wall, Model, LinearModels) {
  const bool jumps = std::is_same_v<Model, Viscoelastic>;
  const double mu = jumps ? std::numeric_limits<double>::infinity() : 1e3;
  check_convergence(std::string(Model::name) + " wall e_t", jumps ? 1 : 2,
                    [&](double h) { return jumps ? with_jumps(0.7, h) : continuous(h); },
                    [&](double h, double ph) { return collision::run<Model>(config(h, ph, true, 35, mu)).e_t - 0.7; });
}

// The paper's model: a single contact gives back e_n^2 of the energy brought (Eqs. 26-27), so
// the grains lose 1 - e_n^2 of their normal kinetic energy; checked to 1e-3 as required, and
// converging. Its duration is not t_c but the t_c/2 + t_a + t_b derived in pournin.hpp.
BOOST_AUTO_TEST_CASE(pournin_single_contact) {
  const auto r = collision::run<Pournin>(config(1.0 / 200, false, 0, 0.5));
  BOOST_CHECK_SMALL(r.ke_loss_normal - (1 - 0.81), 1e-3);
  BOOST_CHECK_CLOSE_FRACTION(r.normal.dissipated() / r.normal.work_in, 1 - 0.81, 1e-9);
  const Pournin::Params p = Pournin::Params::calibrate(config(0.01, false, 0, 0.5).spec);
  const double t_exact = Pournin::single_contact_duration(p);
  BOOST_CHECK_GT(t_exact, 1.02e-4);  // longer than t_c
  check_convergence("pournin e_n", 2, continuous, [&](double h, double ph) {
    return collision::run<Pournin>(config(h, ph, false, 0, 0.5)).e_n - 0.9;
  });
  check_convergence("pournin duration", 2, continuous, [&](double h, double ph) {
    return collision::run<Pournin>(config(h, ph, false, 0, 0.5)).t_c / t_exact - 1.0;
  });
}

// The paper's model in the tangential direction: Eq. (28) fixes only the loading time, so the
// tangential path (loading t_c/2, 2a, 2b with alpha_t, e_t) does not end when the normal one
// does unless both unload alike (e_t = e_n, alpha_t = alpha). A sticky wall impact then ends
// with the tangential spring part way down its path: the measured e_t is -s'(T_n)/s'(0) of the
// scalar law's motion at the normal contact's end T_n, not e_t, and the spring still pulls
// when the contact opens. Solved piecewise in units V = s'(0) = 1 and 1/omega_1 (omega_1 =
// pi/t_c in both directions, per unit effective mass):
//   loading  s = sin t;  2a  s - s0 = (s_M/b) cos(sqrt(b) tau);  2b  harmonic at sqrt(alpha).
// Returns e_t and the force per unit mass left at T_n.
std::pair<double, double> predicted_pournin_e_t(double e2, double a, double T) {
  const double b = Pournin::single_contact_k2a_ratio(a, e2);
  if (T <= 0.5 * pi) return {-std::cos(T), std::sin(T)};
  const double r = (1 - e2) / (1 - a), ta = std::acos(a * (1 - e2) / (1 - a)) / std::sqrt(b);
  double tau = T - 0.5 * pi;
  if (tau <= ta) return {std::sin(std::sqrt(b) * tau) / std::sqrt(b), std::cos(std::sqrt(b) * tau)};
  tau -= ta;
  const double vx = -std::sqrt(e2 - a * r * r), wb = std::sqrt(a);
  const double s_end = r * std::cos(wb * tau) + vx / wb * std::sin(wb * tau);
  return {r * wb * std::sin(wb * tau) - vx * std::cos(wb * tau), a * s_end};
}

BOOST_AUTO_TEST_CASE(pournin_tangential_restitution) {
  const Pournin::Params pn = Pournin::Params::calibrate(config(0.01, true, 35, 0.5).spec);
  const double T_n = Pournin::single_contact_duration(pn) * std::sqrt(pn.k1n);  // in 1/omega_1
  const double sticky = std::numeric_limits<double>::infinity();
  // Matched unloadings: e_t comes out as calibrated, second order. The two springs reach zero
  // within a step of each other; if the tangential one gets there first it loads anew in the
  // opposite direction for at most a step, an error of at most (omega dt)^2/2 more.
  check_convergence("pournin wall e_t, e_t = e_n", 2, [](double h) { return 2 * continuous(h); },
                    [&](double h, double ph) {
                      collision::Config c = config(h, ph, true, 35, sticky);
                      c.spec.e_t = 0.9;
                      c.spec.alpha_t = 0.5;
                      return collision::run<Pournin>(c).e_t - 0.9;
                    });
  // e_t = 0.7, alpha_t = 0.4 (the suite's default): the prediction, not 0.7. The spring force
  // f left at T_n vanishes at once when the contact opens, a jump, so the error is first order
  // (as for the viscoelastic dashpot). We check the order of the error envelope, and that at
  // dt = t_c/800 the run is ten times closer to the prediction than the prediction is to 0.7.
  const auto [predicted, f_end] = predicted_pournin_e_t(0.49, 0.4, T_n);
  BOOST_TEST_MESSAGE("predicted e_t " << predicted << ", spring force left " << f_end);
  std::vector<double> lh, le;
  for (double h : {1.0 / 100, 1.0 / 200, 1.0 / 400, 1.0 / 800}) {
    double e = 0;
    for (int j = 0; j < 16; ++j)
      e = std::max(e, std::abs(collision::run<Pournin>(config(h * (1 + j / 16.0), std::fmod(0.5 + 0.618034 * j, 1.0), true, 35, sticky)).e_t - predicted));
    lh.push_back(std::log(h));
    le.push_back(std::log(e));
  }
  const double order = (le.front() - le.back()) / (lh.front() - lh.back());
  BOOST_TEST_INFO("observed order " << order);
  BOOST_CHECK(order > 0.7 && order < 1.3);
  BOOST_CHECK_LT(std::exp(le.back()), 0.1 * std::abs(predicted - 0.7));
}

// The start of the contact is found on the free flight before it: exact, not rounded to dt.
BOOST_AUTO_TEST_CASE(contact_start_is_located_within_the_step) {
  for (bool wall : {false, true}) {
    const auto r = collision::run<Walton>(config(1.0 / 37, wall, 20, 0.5));
    BOOST_CHECK_SMALL(r.t_start - r.t_touch, 1e-12 * 1e-4);
  }
}

// Sliding through the whole contact (grazing impact, small mu): every step the tangential
// force is mu phi_n, so the tangential impulse is mu times the normal impulse. For the two
// models whose normal force is never tensile, Delta v_t = mu Delta v_n to round-off.
using HysteresisModels = std::tuple<Walton, Pournin>;
BOOST_AUTO_TEST_CASE_TEMPLATE(coulomb_sliding_impulse, Model, HysteresisModels) {
  const double mu = 0.1, th = 80 * pi / 180, v = 0.2;
  auto cfg = config(1.0 / 200, true, 80, mu);
  const auto r = collision::run<Model>(cfg);
  BOOST_CHECK(r.slid);
  // Translational velocities after, from e_n and e_t (wall: u_n fixed, spin adds R w to v_c).
  // Recompute directly instead: normal impulse per mass (1 + e_n) v cos th.
  const double dvn = (1 + r.e_n) * v * std::cos(th);
  // e_t measures the contact-point velocity; with sliding the contact point tangential speed
  // falls by mu dvn (1 + m R^2/I) = 3.5 mu dvn for a solid sphere.
  const double vt0 = v * std::sin(th), vt1 = -r.e_t * vt0;
  BOOST_CHECK_CLOSE_FRACTION(vt0 - vt1, 3.5 * mu * dvn, 1e-9);
}

// The time-step guard against the error it lets through (each model's critical_time_step and
// src/integrator.hpp). At the largest step the guard accepts, the worst restitution error over
// 16 positions of first touch, measured over e_n = 0.1 .. 1 (the paper's model at alpha = 0.1,
// 0.5 and 1 times e_n^2; e_t = 1, so that the normal branch sets the step), relative to the
// target:
//   Walton and the paper's model: at most 1.0 % (the elastic limit e = 1); we allow 1.2 %;
//   viscoelastic: first order (its dashpot jumps, -ln(e)(1 + e) dt/t_c), 1.0 % at e_n = 1 and
//   up to 8.2 % at e_n = 0.3; we allow 1.25 times what is measured, per e_n (the table; measured
//   6.7, 8.2, 7.5, 5.7, 2.3, 0.99 % at e_n = 0.1 ... 1 with the limit of this scheme,
//   test_stability; e_n = 0.5 and the tangential rows were still 1.25 x the errors of the old
//   limit, e_n = 0.9 sat at 1.001 x its measured 2.297 %: all now 1.25 x).
// The tangential guard likewise, on sticky wall impacts with e_t < e_n = 0.9, where the
// tangential branch is the stiffer one: Walton within 0.9 % (allowed 1.2 %), viscoelastic 6.9,
// 8.3, 9.6, 10.0 % at e_t = 0.1, 0.3, 0.5, 0.7 (allowed 1.25 times each; the textbook central-
// difference limit, 23 - 56 % above this scheme's, gives 17, 12, 13 % and must fail here); the
// paper's model against its derived e_t (pournin_tangential_restitution) at e_t = 0.3,
// alpha_t = 0.08, where 2a is eight times stiffer tangentially: 0.0018 (allowed 0.0025).
// A limit computed from a softer branch (Walton's k(1), the paper's k(1) without 2a, the
// viscoelastic one without its damping correction or without the tangential direction) lets
// through steps with errors of 3 % to 200 %.
std::pair<double, double> predicted_pournin_e_t(double e2, double a, double T);

template <class Model>
double worst_error(collision::Config c, bool tangential, double target) {
  const auto p = Model::Params::calibrate(c.spec);
  c.dt = allowed_time_step(Model::critical_time_step(p, true));
  double worst = 0;
  for (int j = 0; j < 16; ++j) {
    c.touch_phase = std::fmod(0.5 + 0.6180339887 * j, 1.0);
    const auto r = collision::run<Model>(c);
    worst = std::max(worst, std::abs((tangential ? r.e_t : r.e_n) - target));
  }
  return worst;
}

using ThreeModels = std::tuple<Viscoelastic, Walton, Pournin>;
BOOST_AUTO_TEST_CASE_TEMPLATE(allowed_step_error, Model, ThreeModels) {
  const bool visco = std::is_same_v<Model, Viscoelastic>;
  const std::vector<std::pair<double, double>> normal_bound{  // viscoelastic: e_n, relative error
      {0.1, 0.084}, {0.3, 0.103}, {0.5, 0.094}, {0.7, 0.071}, {0.9, 0.029}, {1.0, 0.0124}};
  for (const auto& [e, visco_bound] : normal_bound)
    for (double a_frac : {0.1, 0.5, 1.0}) {
      if (!std::is_same_v<Model, Pournin> && a_frac != 0.5) continue;
      collision::Config c = config(1.0, false, 0, 0.5);
      c.spec.e_n = e;
      c.spec.alpha = a_frac * e * e;
      c.spec.e_t = 1.0;  // the softest tangential branch: the normal one sets the step
      c.spec.alpha_t = 0.5;
      const double err = worst_error<Model>(c, false, e) / e;
      BOOST_TEST_MESSAGE(Model::name << " e_n = " << e << ", alpha = " << c.spec.alpha << ": relative e_n error " << err);
      BOOST_TEST_INFO(Model::name << " e_n = " << e << ", alpha = " << c.spec.alpha);
      BOOST_CHECK_LE(err, visco ? visco_bound : 0.012);
    }
  const double inf = std::numeric_limits<double>::infinity();
  if constexpr (std::is_same_v<Model, Pournin>) {
    collision::Config c = config(1.0, true, 35, inf);
    c.spec.e_t = 0.3;
    c.spec.alpha_t = 0.08;
    const Pournin::Params p = Pournin::Params::calibrate(c.spec);
    const double T_n = Pournin::single_contact_duration(p) * std::sqrt(p.k1n);
    const double predicted = predicted_pournin_e_t(0.09, 0.08, T_n).first, err = worst_error<Model>(c, true, predicted);
    BOOST_TEST_MESSAGE("pournin e_t = 0.3, alpha_t = 0.08: e_t error " << err << " (predicted " << predicted << ")");
    BOOST_CHECK_LE(err, 0.0025);
  } else {
    const std::vector<std::pair<double, double>> tangential_bound{{0.1, 0.087}, {0.3, 0.104}, {0.5, 0.120}, {0.7, 0.125}};
    for (const auto& [e_t, visco_bound] : tangential_bound) {
      collision::Config c = config(1.0, true, 35, visco ? inf : 1e3);
      c.spec.e_t = e_t;
      const double err = worst_error<Model>(c, true, e_t) / e_t;
      BOOST_TEST_MESSAGE(Model::name << " e_t = " << e_t << ": relative e_t error " << err);
      BOOST_TEST_INFO(Model::name << " e_t = " << e_t);
      BOOST_CHECK_LE(err, visco ? visco_bound : 0.012);
    }
  }
}

// Why the guard stops at omega dt = 0.3 (src/integrator.hpp): at e = 1 every model is one linear
// spring, omega = pi/t_c. At the step the guard allows (omega dt = 0.3, computed here from omega)
// an elastic collision comes out within about 1 % (allowed_step_error below), while steps the
// guard refuses, well inside linear stability (omega dt < 2), gain energy: 20 % at
// omega dt = 1.3, 2.5 times at 1.9. Worst case over 32 positions of first touch.
BOOST_AUTO_TEST_CASE_TEMPLATE(large_steps_gain_energy_at_collisions, Model, ThreeModels) {
  struct Unchecked : Model {  // to run the steps the guard refuses
    static double critical_time_step(const typename Model::Params&, bool) { return 1e9; }
  };
  collision::Config c = config(1.0, true, 0, 0.5);
  c.spec.e_n = c.spec.e_t = 1.0;
  const double omega = pi / c.spec.t_c;
  const double critical = Model::critical_time_step(Model::Params::calibrate(c.spec), true);
  const double allowed = allowed_time_step(critical);
  BOOST_CHECK_CLOSE_FRACTION(omega * critical, 2.0, 1e-12);  // linear stability: omega dt < 2
  BOOST_CHECK_CLOSE_FRACTION(omega * allowed, 0.3, 1e-12);
  auto worst = [&](double w_dt) {
    double e_max = 0, e_min = 1e300;
    for (int j = 0; j < 32; ++j) {
      c.touch_phase = (j + 0.5) / 32;
      c.dt = w_dt / omega;
      const double e = collision::run<Unchecked>(c).e_n;
      e_max = std::max(e_max, e);
      e_min = std::min(e_min, e);
    }
    return std::pair{e_min, e_max};
  };
  const auto [lo, hi] = worst(omega * allowed);
  BOOST_CHECK_GT(lo, 0.988);
  BOOST_CHECK_LT(hi, 1.012);
  for (double w_dt : {1.3, 1.9}) {
    BOOST_CHECK_THROW(check_time_step(w_dt / omega, critical), ParameterError);
    BOOST_CHECK_GT(worst(w_dt).second, w_dt < 1.5 ? 1.15 : 2.0);
  }
}

// Stiff and extreme settings: elastic (e = 1), nearly plastic (e = 0.01: a dashpot near critical
// damping, Walton's k(2a) = 1e4 k(1)), the paper's model at alpha = e^2 (vertical 2a), at time
// steps up to the allowed limit, in an oblique grain collision. The runs must stay finite, and the
// kinetic energy kept may differ from e^2 by at most (omega dt)^2 (omega dt <= 0.3), either way:
// the laws reverse at the last sample before the maximum, when the grains may still carry up to
// that fraction as kinetic energy (speed below omega v dt); the viscoelastic restitution may in
// addition be off by its dashpot jumps, -ln(e)(1+e) dt/t_c. (A loose bound: the error the allowed
// step actually lets through is measured in allowed_step_error.)
using AllModels = std::tuple<Viscoelastic, Walton, Pournin>;
BOOST_AUTO_TEST_CASE_TEMPLATE(extreme_parameters_stay_finite, Model, AllModels) {
  for (double e : {1.0, 0.5, 0.01})
    for (double frac : {0.05, 0.5, 1.0}) {
      collision::Config c = config(1.0 / 200, false, 20, std::numeric_limits<double>::infinity());
      c.spec.e_n = e;
      c.spec.e_t = e;
      c.spec.alpha = e * e;  // the paper's model at its bound
      c.spec.alpha_t = e * e;
      const auto p = Model::Params::calibrate(c.spec);
      c.dt = frac * allowed_time_step(Model::critical_time_step(p, true));
      const auto r = collision::run<Model>(c);
      BOOST_TEST_INFO(Model::name << " e = " << e << ", dt = " << frac << " x allowed");
      BOOST_CHECK(std::isfinite(r.e_n) && std::isfinite(r.e_t) && std::isfinite(r.t_c));
      BOOST_CHECK_GE(r.e_n, 0.0);
      const double w_dt = 0.3 * frac;
      const double jump = std::is_same_v<Model, Viscoelastic> ? -std::log(e) * (1 + e) * c.dt / c.spec.t_c : 0.0;
      BOOST_CHECK_LE(r.e_n * r.e_n, (e + jump) * (e + jump) + w_dt * w_dt);
      BOOST_CHECK_GE(r.e_n * r.e_n, std::max(e - jump, 0.0) * std::max(e - jump, 0.0) - w_dt * w_dt);
    }
}

// The models' own ledgers (normal + tangential dissipation, once the contact has closed) against
// the kinetic energy the grains actually lost (translation and spin): the two differ by the
// integrator's energy error only. Measured over dt = t_c/100 .. t_c/400, 16 step sizes and
// positions of first touch per octave, the worst difference relative to the kinetic energy
// brought is C h^p (h = dt/t_c): first order where a force jumps (the viscoelastic dashpot at
// touch and release; the paper's tangential spring, still loaded when the contact opens, if
// e_t != e_n), otherwise second order. We allow 1.5 C h^p with C the measured coefficient (in
// the table; with t_c/dt an integer the viscoelastic C would look seven times smaller: the
// errors at touch and release then cancel). A ledger that starts at the wrong point, closes a wall contact with
// the wrong rate, books sliding with the uncapped force, or keeps an opened spring's energy as
// stored is off by 4 to 1000 times that.
struct LedgerCase {
  const char* what;
  bool wall;
  double angle, mu, e_t;
  int order;
  double coefficient;  // measured: worst |ledger - KE lost| / (KE0 h^order)
};

template <class Model>
void check_ledger(const LedgerCase& k) {
  double measured = 0;
  for (double h0 : {1.0 / 100, 1.0 / 200, 1.0 / 400})
    for (int j = 0; j < 16; ++j) {
      const double h = h0 * (1.0 + j / 16.0);
      collision::Config c = config(h, std::fmod(0.5 + 0.6180339887 * j, 1.0), k.wall, k.angle, k.mu);
      c.spec.e_t = k.e_t;
      double ke0 = -1, ke1 = 0;
      const auto r = collision::run<Model>(c, [&](const auto& sim) {
        if (ke0 < 0) ke0 = sim.kinetic_energy();
        ke1 = sim.kinetic_energy();
      });
      const double booked = r.normal.dissipated() + r.tangential.dissipated();
      const double err = std::abs(booked - (ke0 - ke1)) / ke0;
      measured = std::max(measured, err / std::pow(h, k.order));
      BOOST_TEST_INFO(Model::name << " " << k.what << " at dt = t_c * " << h);
      BOOST_CHECK_LE(err, 1.5 * k.coefficient * std::pow(h, k.order));
    }
  BOOST_TEST_MESSAGE(Model::name << " " << k.what << ": measured coefficient " << measured << " (order " << k.order << ")");
}

BOOST_AUTO_TEST_CASE(ledgers_account_for_the_energy_the_grains_lose) {
  const double inf = std::numeric_limits<double>::infinity();
  for (const LedgerCase& k : {LedgerCase{"head-on pair", false, 0, 0.5, 0.7, 1, 0.29},
                              LedgerCase{"head-on wall", true, 0, 0.5, 0.7, 1, 0.29},
                              LedgerCase{"sticky wall", true, 35, inf, 0.7, 1, 0.23},
                              LedgerCase{"sliding wall", true, 60, 0.2, 0.7, 1, 0.23}})
    check_ledger<Viscoelastic>(k);
  for (const LedgerCase& k : {LedgerCase{"sticky wall", true, 35, 1e3, 0.7, 2, 1.25},
                              LedgerCase{"sliding wall", true, 80, 0.1, 0.7, 2, 0.06},
                              LedgerCase{"oblique pair", false, 60, 0.3, 0.7, 2, 0.48}})
    check_ledger<Walton>(k);
  for (const LedgerCase& k : {LedgerCase{"sticky wall, e_t = e_n", true, 35, inf, 0.9, 2, 1.51},
                              LedgerCase{"sticky wall, e_t != e_n", true, 35, inf, 0.7, 1, 0.04},
                              LedgerCase{"sliding wall", true, 80, 0.1, 0.7, 2, 0.105},
                              LedgerCase{"oblique pair", false, 60, 0.3, 0.7, 2, 0.61}})
    check_ledger<Pournin>(k);
}

// Eq. (8) while the viscoelastic normal force is tensile, the last (2/pi) atan(|ln e|/pi) of the
// contact (23 % at e_n = 0.3): no tangential force at all with a finite mu, and never more than
// mu phi_n before. An oblique wall impact that slides, then sticks.
BOOST_AUTO_TEST_CASE(no_friction_while_the_normal_force_is_tensile) {
  collision::Config c = config(1.0 / 200, true, 30, 0.5);
  c.spec.e_n = 0.3;
  int tensile = 0, compressive = 0;
  bool slid = false;
  collision::run<Viscoelastic>(c, [&](const auto& sim) {
    for (const auto& k : sim.wall_contacts()) {
      const double ft = k.tangential.force.norm();
      BOOST_REQUIRE_LE(ft, 0.5 * std::max(k.normal_force, 0.0) * (1 + 1e-12));
      if (k.normal_force < 0) {
        ++tensile;
        BOOST_REQUIRE_EQUAL(ft, 0.0);
      } else {
        ++compressive;
        slid = slid || k.tangential.state.branch == Branch::sliding;
      }
    }
  });
  BOOST_CHECK(slid);
  BOOST_CHECK_CLOSE_FRACTION(double(tensile) / (tensile + compressive), 2 / pi * std::atan(-std::log(0.3) / pi), 0.05);
}

// Two unequal grains (radii 4 and 7 mm, masses 1:5.4), spinning, meet obliquely in 3D with
// friction. Linear momentum is conserved to round-off (Newton's third law). Angular momentum
// about the origin, L = sum m x ^ v + I w, changes over a kick of length h by
// h sum (x ^ F + torque) = -h sum xi_n u_n ^ f (Eq. 17 puts the lever arm at R, not at the
// overlapping contact point), and not at all over a drift: so, exactly, L(end) - L(0) =
// -dt sum over steps of G, G = sum over contacts of xi_n u_n ^ f. And the contact lasts t_c
// (the paper's model: its derived duration), which depends on m_eff of Eq. (19), not seen with
// equal grains: the samples in contact span it to within two steps.
struct PairScene : SceneTraits {};
// The two unequal grains (radii 4 and 7 mm, masses 1:5.4), closing at 0.3 m/s, angle_deg off
// their line of centres dir, touching between two samples 0.3 t_c after the start.
namespace unequal {
constexpr double R1 = 0.004, R2 = 0.007, m1 = 2e-3, speed = 0.3;
const double m2 = m1 * std::pow(R2 / R1, 3);
const Vec3 dir = Vec3(1, 0.3, -0.2).normalized();
template <class Sim>
void add(Sim& sim, double angle_deg, double t_c, double dt, const Vec3& w1 = Vec3::Zero(), const Vec3& w2 = Vec3::Zero()) {
  const double th = angle_deg * pi / 180;
  const Vec3 side = dir.cross(Vec3::UnitZ()).normalized();
  const Vec3 v_rel = -speed * (std::cos(th) * dir + std::sin(th) * side);  // grain 2 relative to 1
  const Vec3 x2 = (R1 + R2) * dir - (0.3 * t_c + 0.37 * dt) * v_rel;
  sim.particles.add(Vec3::Zero(), R1, m1, -m2 / (m1 + m2) * v_rel, w1);
  sim.particles.add(x2, R2, m2, m1 / (m1 + m2) * v_rel, w2);
}
}  // namespace unequal
template <class Model>
void unequal_pair(double angle_deg, bool spin) {
  ContactSpec s;
  s.e_n = 0.8; s.e_t = 0.6; s.t_c = 1e-4; s.mu = 0.3; s.alpha = 0.5; s.alpha_t = 0.3;
  const auto p = Model::Params::calibrate(s);
  const double dt = s.t_c / 200;
  Simulator<Model, PairScene> sim(p, dt);
  using namespace unequal;
  add(sim, angle_deg, s.t_c, dt, spin ? Vec3(50, -20, 10) : Vec3::Zero(), spin ? Vec3(-5, 30, 40) : Vec3::Zero());
  auto momentum = [&] { return Vec3(m1 * sim.particles.v[0] + m2 * sim.particles.v[1]); };
  auto angular = [&] {
    Vec3 L = Vec3::Zero();
    for (int k = 0; k < 2; ++k)
      L += sim.particles.m[k] * sim.particles.x[k].cross(sim.particles.v[k]) + sim.particles.I[k] * sim.particles.w[k];
    return L;
  };
  const Vec3 P0 = momentum(), L0 = angular();
  Vec3 G = Vec3::Zero();
  double t_first = -1, t_last = 0;
  for (long n = 0; n < 2000; ++n) {
    sim.step();
    for (const auto& c : sim.pair_contacts()) {
      G += c.overlap * c.u.cross(c.force);
      const bool acting = std::is_same_v<Model, Walton> ? c.normal_force > 0 : true;
      if (acting) { if (t_first < 0) t_first = sim.time; t_last = sim.time; }
    }
    if (t_first > 0 && sim.pair_contacts().empty()) break;
  }
  BOOST_REQUIRE(t_first > 0 && sim.pair_contacts().empty());
  const double Lscale = m2 * (R1 + R2) * speed + sim.particles.I[1] * 40;
  BOOST_TEST_INFO(Model::name << " at " << angle_deg << " degrees");
  BOOST_CHECK_SMALL((momentum() - P0).norm(), 1e-14 * m2 * speed);
  BOOST_CHECK_SMALL((angular() - L0 + dt * G).norm(), 1e-12 * Lscale);
  BOOST_CHECK_GT((dt * G).norm(), 0.0);
  double t_c = s.t_c;
  if constexpr (std::is_same_v<Model, Pournin>) t_c = Pournin::single_contact_duration(p);
  if (angle_deg == 0) {  // first and last samples in contact lie within a step of the events
    BOOST_CHECK_LE(t_last - t_first, t_c + 1e-9 * dt);
    BOOST_CHECK_GE(t_last - t_first, t_c - 2 * dt - 1e-9 * dt);
  }
}

BOOST_AUTO_TEST_CASE_TEMPLATE(unequal_grains_conserve_momenta, Model, ThreeModels) {
  unequal_pair<Model>(0, false);
  unequal_pair<Model>(50, true);
  unequal_pair<Model>(75, true);
}

// Eq. (20) between unequal grains: m_t = 1/(1/m1 + 1/m2 + R1^2/I1 + R2^2/I2). With equal grains
// a typo in the rotational terms (R1^2/I1 twice) changes nothing, so this takes radii 4 and 7 mm
// (masses 1:5.4; the typo would make m_t 0.67 of itself). A sticky (mu = inf) viscoelastic
// impact at 5 degrees: the contact plane turns by v_t t_c/(R1 + R2) = 2.4e-4 rad only, so the
// tangential motion is the calibrated oscillator of m_t and e_t must come out as on a wall,
// within the wall's bound with_jumps(e_t, h) (dashpot jumps) plus 1e-3 for the turning plane
// (about 4x the angle, whose effect is of its order). Measured: 7.6e-4, against the bound 2.6e-3;
// the typo moves e_t by 7.0e-3.
BOOST_AUTO_TEST_CASE(unequal_pair_tangential_restitution) {
  ContactSpec s;
  s.e_n = 0.9; s.e_t = 0.7; s.t_c = 1e-4; s.mu = std::numeric_limits<double>::infinity();
  const auto p = Viscoelastic::Params::calibrate(s);
  const double h = 1.0 / 400, dt = h * s.t_c;
  Simulator<Viscoelastic, PairScene> sim(p, dt);
  using namespace unequal;
  add(sim, 5, s.t_c, dt);
  auto vc = [&](const Vec3& u) {
    const Particles& q = sim.particles;
    return contact_velocity(u, q.v[0], q.v[1], q.w[0], q.w[1], R1, R2);
  };
  // Before: the free flight's contact velocity at touch (normal dir), its tangential part.
  const Vec3 vt0 = vc(dir) - vc(dir).dot(dir) * dir, t0 = vt0.normalized();
  Vec3 u_last = dir;
  bool touched = false;
  for (long n = 0; n < 4000; ++n) {
    sim.step();
    if (!sim.pair_contacts().empty()) { touched = true; u_last = sim.pair_contacts()[0].u; }
    if (touched && sim.pair_contacts().empty()) break;
  }
  BOOST_REQUIRE(touched && sim.pair_contacts().empty());
  // After: the same component in the plane of the last contact normal (turned by 2.4e-4 rad).
  const Vec3 t1 = (t0 - t0.dot(u_last) * u_last).normalized();
  const double e_t = -vc(u_last).dot(t1) / vt0.norm();
  BOOST_TEST_MESSAGE("unequal pair e_t = " << e_t << " (target 0.7)");
  BOOST_CHECK_SMALL(e_t - 0.7, with_jumps(0.7, h) + 1e-3);
}

// A viscoelastic contact closes between two samples: its ledger ends at (0, c xi'), the dashpot at
// the closing rate, which is minus the separation speed: a tensile force c e_n v, for a wall as
// for a grain pair. (The rate is the predicted one; it differs from the final velocity by the
// last kick, a relative -2 ln(e) dt/t_c = 0.1 %.)
BOOST_AUTO_TEST_CASE(viscoelastic_contact_closes_at_its_closing_rate) {
  for (bool wall : {false, true}) {
    collision::Config c = config(1.0 / 200, wall, 0, 0.5);
    double phi_end = 0, m_eff = 0;
    int closed = 0;
    const auto r = collision::run<Viscoelastic>(c, [&](const auto& sim) {
      for (const auto& k : wall ? sim.closed_wall_contacts() : sim.closed_pairs()) {
        phi_end = k.normal.phi;
        m_eff = k.m_eff;
        ++closed;
      }
    });
    BOOST_TEST_INFO((wall ? "wall" : "pair"));
    BOOST_REQUIRE_EQUAL(closed, 1);
    const double c_n = Viscoelastic::Params::calibrate(c.spec).cn * m_eff;
    BOOST_CHECK_CLOSE_FRACTION(phi_end, -c_n * r.e_n * c.speed, 0.005);
  }
}

// Grains that go through each other stop the run (Simulator::check_contact): (1) a contact so soft
// for the impact that the overlap would reach 0.3 R (t_c chosen so that v/omega = 0.3 R, omega
// the loading branch's frequency) must stop (beyond deepest_overlap = 0.2 R), at 0.15 R it must
// not (the 20 % edge itself: tests/test_extreme.cpp); (2) a grazing impact (impact parameter
// 1.7 R) at 1.6 radii per step, sampled 0.8 R before and 0.8 R after the closest approach: the
// overlap there is 0.12 R, below the depth stop, but the normal turns by 2 atan(0.8/1.7) = 50
// degrees in one step, and that must stop the run too.
BOOST_AUTO_TEST_CASE_TEMPLATE(grains_going_through_each_other_stop_the_run, Model, ThreeModels) {
  auto fails = [](const collision::Config& c, const std::string& why) {
    try {
      collision::run<Model>(c);
    } catch (const std::runtime_error& e) {
      BOOST_TEST_INFO(e.what());
      BOOST_CHECK(std::string(e.what()).find(why) != std::string::npos);
      return true;
    }
    return false;
  };
  for (double depth : {0.3, 0.15}) {
    collision::Config c = config(1.0 / 200, false, 0, 0.5);
    const double w = c.speed / (depth * c.radius);  // Walton: omega_1 = pi (1 + e)/(2 t_c), else pi/t_c
    c.spec.t_c = pi / w * (std::is_same_v<Model, Walton> ? (1 + c.spec.e_n) / 2 : 1.0);
    c.dt = c.spec.t_c / 200;
    BOOST_TEST_INFO("overlap about " << depth << " R");
    BOOST_CHECK_EQUAL(fails(c, "more than 20 % of the smaller radius"), depth > 0.2);
  }
  collision::Config c = config(1.0 / 200, false, std::asin(0.85) * 180 / pi, 0.5);
  c.speed = 1.6 * c.radius / c.dt;
  c.touch_phase = 1 - (2 * std::sqrt(1 - 0.85 * 0.85) - 0.8) / 1.6;  // touches at 1.054 R before: first sample at 0.8 R
  BOOST_CHECK(fails(c, "turned by more than 45 degrees"));
}

// Between two grains the contact plane turns during the impact (by about 10 degrees here), and
// the spring is carried with it and loaded by -v_c,t dt at mid-step (src/kinematics.hpp,
// Simulator::evaluate): a symmetric split, hence second order. The measured e_t of a sticky
// oblique pair impact (Walton, whose law is second order on its own) converges to its dt -> 0
// value (taken at dt = t_c/6400, whose own error is below 1e-7) at order 2, within the
// (omega dt)^2/2 of the other quantities.
BOOST_AUTO_TEST_CASE(pair_tangential_restitution_is_second_order) {
  const double ref = collision::run<Walton>(config(1.0 / 6400, 0.5, false, 35, 1e3)).e_t;
  check_convergence("walton pair e_t", 2, continuous, [&](double h, double ph) {
    return collision::run<Walton>(config(h, ph, false, 35, 1e3)).e_t - ref;
  });
}

// The clamped tensile force (models/viscoelastic.hpp, --tensile): with Eq. (22)'s coefficients
// the clamped contact restitutes e exp(2 r atan r), r = -ln(e)/pi (0.902026 for 0.9, 0.5449 for
// 0.5), its force lasting t_c (1 - 2 atan(r)/pi); recalibrated (clamp-calibrated) it restitutes
// e over a force of duration t_c. Worst over 8 event phases at t_c/dt = 400 with the event
// policy (second order: the clamped force ends with a kink, not a jump), within 5e-5 (measured
// 9e-6 at e = 0.9 .. 3.3e-5 at 0.2), while the clamp moves e_n by 2e-3 .. 0.12: the check is
// not loose. Then e_t on a sticky wall impact (e_t = 0.5, 35 degrees, t_c/dt = 2000): the
// tensile tail carries no friction, so a finite mu (1e3) gives 0.5135 (0.5145 at t_c/dt = 400:
// first order, the spring is cut when the normal force changes sign) with the tensile force
// kept or clamped uncalibrated, and 0.5 (within 1e-3) with clamp-calibrated, whose force ends
// exactly at t_c; mu = inf keeps the spring acting in the force-free overlap after t_c and
// gives 0.4835 there.
BOOST_AUTO_TEST_CASE(clamped_tensile_force) {
  auto run = [](double e, Tensile t, double mu, bool wall, int j, double n = 400) {
    collision::Config c = config(1.0 / n, wall, wall ? 35 : 0, mu);
    c.spec.e_n = e;
    c.spec.e_t = 0.5;
    c.spec.tensile = t;
    c.dt = c.spec.t_c / (n + j / 8.0);
    c.touch_phase = std::fmod(0.5 + 0.6180339887 * j, 1.0);
    return collision::run<Viscoelastic, EventVerlet>(c);
  };
  for (double e : {0.9, 0.5, 0.2}) {
    const double r = -std::log(e) / pi, clamped = e * std::exp(2 * r * std::atan(r));
    double worst_clamp = 0, worst_cal = 0, worst_tc = 0, worst_tc_cal = 0;
    for (int j = 0; j < 8; ++j) {
      const auto a = run(e, Tensile::clamp, 0.5, false, j), b = run(e, Tensile::clamp_calibrated, 0.5, false, j);
      worst_clamp = std::max(worst_clamp, std::abs(a.e_n - clamped));
      worst_cal = std::max(worst_cal, std::abs(b.e_n - e));
      worst_tc = std::max(worst_tc, std::abs(a.t_c / 1e-4 - (1 - 2 * std::atan(r) / pi)));
      worst_tc_cal = std::max(worst_tc_cal, std::abs(b.t_c / 1e-4 - 1));
    }
    BOOST_TEST_MESSAGE("clamp e = " << e << ": e_n " << clamped << " (predicted), worst error " << worst_clamp
                                    << "; recalibrated " << worst_cal << "; t_c " << worst_tc << ", " << worst_tc_cal);
    BOOST_TEST_INFO("e = " << e);
    BOOST_CHECK_GT(clamped - e, 2e-3);
    BOOST_CHECK_LE(worst_clamp, 5e-5);
    BOOST_CHECK_LE(worst_cal, 5e-5);
    BOOST_CHECK_LE(worst_tc, 5e-5);
    BOOST_CHECK_LE(worst_tc_cal, 5e-5);
  }
  BOOST_CHECK_CLOSE_FRACTION(0.9 * std::exp(2 * (-std::log(0.9) / pi) * std::atan(-std::log(0.9) / pi)), 0.90203, 1e-5);
  const double inf = std::numeric_limits<double>::infinity();
  BOOST_CHECK_CLOSE_FRACTION(run(0.9, Tensile::keep, 1e3, true, 0, 2000).e_t, 0.5135, 1e-3);
  BOOST_CHECK_CLOSE_FRACTION(run(0.9, Tensile::clamp, 1e3, true, 0, 2000).e_t, 0.5135, 1e-3);
  BOOST_CHECK_SMALL(run(0.9, Tensile::clamp_calibrated, 1e3, true, 0, 2000).e_t - 0.5, 1e-3);
  BOOST_CHECK_SMALL(run(0.9, Tensile::keep, inf, true, 0, 2000).e_t - 0.5, 1e-4);
  BOOST_CHECK_CLOSE_FRACTION(run(0.9, Tensile::clamp_calibrated, inf, true, 0, 2000).e_t, 0.4835, 1e-3);
  // a clamped dashpot cannot restitute less than exp(-2)
  ContactSpec s;
  s.e_n = 0.13;
  s.tensile = Tensile::clamp_calibrated;
  BOOST_CHECK_THROW(Viscoelastic::Params::calibrate(s), ParameterError);
}
