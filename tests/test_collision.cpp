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

// Why the time step is limited to omega dt <= 0.3 (src/integrator.hpp): an elastic collision
// (all three models reduce to one linear spring at e = 1) integrated at larger steps comes out
// with restitution far from 1 depending on where it falls between samples, while at 0.3 it
// stays within about 1 %. Worst case over 32 positions of first touch.
BOOST_AUTO_TEST_CASE(large_steps_gain_energy_at_collisions) {
  auto worst = [](double w_dt) {
    double e_max = 0;
    for (int j = 0; j < 32; ++j) {
      collision::Config c = config(1.0, (j + 0.5) / 32, true, 0, 0.5);
      c.spec.e_n = 1.0;
      c.dt = w_dt / (pi / c.spec.t_c);
      struct Unchecked : Viscoelastic {  // bypass the time-step check to show what it prevents
        static double critical_time_step(const Params&, bool) { return 1e9; }
      };
      e_max = std::max(e_max, collision::run<Unchecked>(c).e_n);
    }
    return e_max;
  };
  BOOST_CHECK_LT(worst(0.3), 1.012);
  BOOST_CHECK_GT(worst(1.3), 1.15);
  BOOST_CHECK_GT(worst(1.9), 2.0);  // still "stable" (omega dt < 2), yet 2.5 times faster
}

// Stiff and extreme settings: elastic (e = 1), nearly plastic (e = 0.01: a dashpot near critical
// damping, Walton's k(2a) = 1e4 k(1)), the paper's model at alpha = e^2 (vertical 2a), at time
// steps up to the allowed limit. The runs must stay finite, and the kinetic energy kept may
// exceed e^2 by at most (omega dt)^2 (omega dt <= 0.3): the laws reverse at the last sample
// before the maximum, when the grains may still carry up to that fraction as kinetic energy
// (speed below omega v dt), which a soft final branch (alpha = e^2 = 1e-4) then hands back; the
// viscoelastic restitution may in addition be off by its dashpot jumps, -ln(e)(1+e) dt/t_c.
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
    }
}
