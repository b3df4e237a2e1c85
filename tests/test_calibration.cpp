// Calibration (Eqs. 22, 24, 28), the printed c_t of Eq. (22), and the refusal of bad input.
#define BOOST_TEST_MODULE calibration
#include <boost/test/unit_test.hpp>

#include "cases/collision/collision.hpp"
#include "models/pournin.hpp"
#include "models/viscoelastic.hpp"
#include "models/walton.hpp"

using namespace dem;

namespace {
const double inf = std::numeric_limits<double>::infinity(), NaN = std::numeric_limits<double>::quiet_NaN();
ContactSpec spec(double e_n, double e_t, double t_c, double mu = 0.5, double alpha = 0.5) {
  ContactSpec s;
  s.e_n = e_n; s.e_t = e_t; s.t_c = t_c; s.mu = mu; s.alpha = alpha;
  s.alpha_t = alpha * 0.5;
  return s;
}
}  // namespace

// By hand, with e_n != e_t (and alpha != alpha_t) so that a coefficient computed from the
// other direction's target shows.
BOOST_AUTO_TEST_CASE(coefficients_by_hand) {
  // e_n = 0.5, e_t = 0.8, t_c = 2 ms, per unit effective mass.
  const double ln = std::log(0.5), lt = std::log(0.8), t = 2e-3;
  const auto v = Viscoelastic::Params::calibrate(spec(0.5, 0.8, t, 0.3));
  BOOST_CHECK_CLOSE_FRACTION(v.kn, (pi * pi + ln * ln) / (t * t), 1e-14);
  BOOST_CHECK_CLOSE_FRACTION(v.cn, -2 * ln / t, 1e-14);
  BOOST_CHECK_CLOSE_FRACTION(v.kt, (pi * pi + lt * lt) / (t * t), 1e-14);
  BOOST_CHECK_CLOSE_FRACTION(v.ct, -2 * lt / t, 1e-14);  // not the printed -lt/t
  BOOST_CHECK_EQUAL(v.mu, 0.3);
  const auto w = Walton::Params::calibrate(spec(0.5, 0.8, t));
  BOOST_CHECK_CLOSE_FRACTION(w.k1n, std::pow(pi * 1.5 / (2 * t), 2), 1e-14);
  BOOST_CHECK_CLOSE_FRACTION(w.k2n, std::pow(pi * 1.5 / (2 * t * 0.5), 2), 1e-14);
  BOOST_CHECK_CLOSE_FRACTION(w.k1t, std::pow(pi * 1.8 / (2 * t), 2), 1e-14);
  BOOST_CHECK_CLOSE_FRACTION(w.k2t, std::pow(pi * 1.8 / (2 * t * 0.8), 2), 1e-14);
  ContactSpec ps = spec(0.9, 0.6, t, 0.5, 0.5);
  ps.alpha_t = 0.3;  // <= e_t^2 = 0.36
  const auto p = Pournin::Params::calibrate(ps);
  BOOST_CHECK_CLOSE_FRACTION(p.k1n, std::pow(pi / t, 2), 1e-14);  // t(1) = t_c/2 in Eq. (28)
  BOOST_CHECK_CLOSE_FRACTION(p.k1t, std::pow(pi / t, 2), 1e-14);
  BOOST_CHECK_CLOSE_FRACTION(p.e2n, 0.81, 1e-14);
  BOOST_CHECK_CLOSE_FRACTION(p.e2t, 0.36, 1e-14);
  BOOST_CHECK_EQUAL(p.alpha, 0.5);
  BOOST_CHECK_EQUAL(p.alpha_t, 0.3);
  ps.alpha = 0.2;
  ps.alpha_t = NaN;  // defaults to alpha
  BOOST_CHECK_EQUAL(Pournin::Params::calibrate(ps).alpha_t, 0.2);
  // Effective masses of Eqs. (19)-(20): unequal grains, and two equal solid spheres
  // (m_t = 2/7 m_eff).
  BOOST_CHECK_CLOSE_FRACTION(effective_mass(2.0, 3.0), 1.2, 1e-14);
  BOOST_CHECK_CLOSE_FRACTION(tangential_mass(1.2, 0.5, 0.25), 1.0 / (1.0 / 1.2 + 0.75), 1e-14);
  const double m = 3.0, m_eff = effective_mass(m, m), r2I = 1.0 / (0.4 * m);
  BOOST_CHECK_CLOSE_FRACTION(tangential_mass(m_eff, r2I, r2I), 2.0 / 7.0 * m_eff, 1e-14);
}

// Eq. (22) prints c_t = -ln(e_t) / (t_c (1/m_eff + R1^2/I1 + R2^2/I2)), half the damping
// of the normal direction's form. With it, the tangential oscillator of Eq. (21)
//   xi_t = A exp(-g t) sin(w t),  g = c_t/(2 m_t) = -ln(e_t)/(2 t_c),
//   w^2 = k_t/m_t - g^2 = (pi^2 + ln^2 e_t)/t_c^2 - g^2
// does not end its half period at t_c, and at t_c gives
//   e_t = -exp(-g t_c) (cos(w t_c) - g/w sin(w t_c)),
// not the target. The simulation with the printed value agrees with this prediction; with
// the factor 2 restored it gives the target.
BOOST_AUTO_TEST_CASE(printed_tangential_damping_misses_the_target) {
  collision::Config cfg;
  cfg.spec = spec(0.9, 0.5, 1e-4, inf);
  cfg.wall = true;
  cfg.angle_deg = 40;
  cfg.dt = 1e-4 / 2000;
  const double tc = cfg.spec.t_c, l = std::log(0.5);

  struct Printed : Viscoelastic {
    struct Params : Viscoelastic::Params {
      static Params calibrate(const ContactSpec& s, bool = true) {
        Params p;
        static_cast<Viscoelastic::Params&>(p) = Viscoelastic::Params::calibrate(s);
        p.ct *= 0.5;  // Eq. (22) as printed
        return p;
      }
    };
  };
  const double e_printed = collision::run<Printed>(cfg).e_t;
  const double g = -l / (2 * tc), w = std::sqrt((pi * pi + l * l) / (tc * tc) - g * g);
  const double predicted = -std::exp(-g * tc) * (std::cos(w * tc) - g / w * std::sin(w * tc));
  BOOST_CHECK_CLOSE_FRACTION(e_printed, predicted, 1e-3);  // dt = t_c/2000: see test_collision
  BOOST_CHECK_GT(std::abs(predicted - 0.5), 0.1);
  BOOST_CHECK_SMALL(collision::run<Viscoelastic>(cfg).e_t - 0.5, 1e-3);
}

template <class Model>
void refused(const ContactSpec& s, const std::string& option) {
  try {
    Model::Params::calibrate(s);
  } catch (const ParameterError& e) {
    const std::string msg = e.what();
    BOOST_TEST_INFO(msg);
    BOOST_CHECK(msg.find(option + " = ") == 0);
    BOOST_CHECK(msg.find("allowed") != std::string::npos);
    BOOST_CHECK(msg.find('\n') == std::string::npos);
    return;
  }
  BOOST_ERROR(std::string(Model::name) + " accepted a bad " + option);
}

using Models = std::tuple<Viscoelastic, Walton, Pournin>;

BOOST_AUTO_TEST_CASE_TEMPLATE(bad_parameters_are_refused, Model, Models) {
  for (double e : {0.0, -0.1, 1.0000001, 1.5, NaN, inf}) {
    refused<Model>(spec(e, 0.5, 1e-4), "--e-n");
    refused<Model>(spec(0.9, e, 1e-4), "--e-t");
  }
  for (double t : {0.0, -1e-4, NaN, inf, 1e-300, 1e151}) refused<Model>(spec(0.9, 0.5, t), "--t-c");  // 1/t_c^2 must stay finite
  for (double mu : {-0.1, NaN}) refused<Model>(spec(0.9, 0.5, 1e-4, mu), "--mu");
  // Limits that are allowed.
  BOOST_CHECK_NO_THROW(Model::Params::calibrate(spec(1.0, 1.0, 1e-4, inf, 0.25)));
  BOOST_CHECK_NO_THROW(Model::Params::calibrate(spec(0.9, 0.9, 1e-4, 0.0)));
}

BOOST_AUTO_TEST_CASE(alpha_bound_is_e_n_squared) {
  for (double a : {0.0, -0.1, 0.82, 0.9, NaN}) refused<Pournin>(spec(0.9, 0.9, 1e-4, 0.5, a), "--alpha");
  BOOST_CHECK_NO_THROW(Pournin::Params::calibrate(spec(0.9, 0.9, 1e-4, 0.5, 0.81)));
  ContactSpec s = spec(0.9, 0.6, 1e-4);
  s.alpha_t = 0.37;  // > e_t^2 = 0.36
  refused<Pournin>(s, "--alpha-t");
  // The paper's Fig. 6 value alpha = 0.9 at e_n = 0.9 is refused; at e_n = 0.95 it is allowed.
  refused<Pournin>(spec(0.9, 0.9, 1e-4, 0.5, 0.9), "--alpha");
  BOOST_CHECK_NO_THROW(Pournin::Params::calibrate(spec(0.95, 0.95, 1e-4, 0.5, 0.9)));
}

BOOST_AUTO_TEST_CASE_TEMPLATE(unstable_time_step_is_refused, Model, Models) {
  collision::Config cfg;
  cfg.spec = spec(0.9, 0.9, 1e-4, 0.5, 0.5);
  const double limit = allowed_time_step(Model::critical_time_step(Model::Params::calibrate(cfg.spec), true));
  BOOST_CHECK_GT(limit, 1e-4 / 200);  // the default t_c/200 is inside
  for (double dt : {1.01 * limit, 10 * limit, -1e-6, 0.0 - 1e-300}) {
    cfg.dt = dt;
    BOOST_CHECK_THROW(collision::run<Model>(cfg), ParameterError);
  }
  // At the limit a collision is resolved: finite, and its restitution within about 1 %.
  cfg.dt = limit;
  const auto r = collision::run<Model>(cfg);
  BOOST_CHECK(std::isfinite(r.e_n) && std::isfinite(r.t_c));
  BOOST_CHECK_SMALL(r.e_n - 0.9, 0.02);
}

// The time-step check itself: zero, negative and non-finite steps are refused, the allowed step
// (0.15 of the stability limit, omega dt <= 0.3) is accepted, just above it is not.
BOOST_AUTO_TEST_CASE(time_step_check_bounds) {
  const double critical = 2e-5;
  for (double dt : {0.0, -1e-9, NaN, inf, -inf, 0.1500001 * critical})
    BOOST_CHECK_THROW(check_time_step(dt, critical), ParameterError);
  BOOST_CHECK_NO_THROW(check_time_step(0.15 * critical, critical));
  BOOST_CHECK_NO_THROW(check_time_step(1e-12, critical));
  BOOST_CHECK_CLOSE_FRACTION(allowed_time_step(critical), 0.15 * critical, 1e-15);
}
