// The bead column of Sec. IV through the engine (cases/column).
#define BOOST_TEST_MODULE column
#include <boost/test/unit_test.hpp>

#include "cases/column/column.hpp"
#include "models/pournin.hpp"
#include "models/viscoelastic.hpp"
#include "models/walton.hpp"

using namespace dem;
using Models = std::tuple<Viscoelastic, Walton, Pournin, PourninGross>;

namespace {
column::Config config(double gap) {
  column::Config c;  // the paper's defaults: 10 beads, 0.188 kg, v0 = -0.2 m/s, e_n = 0.9
  c.gap = gap;
  return c;
}
}  // namespace

// At l_i = 5e-4 m every contact is a single contact (one loading, one unloading per episode):
// each dissipates 1 - e_n^2 of the energy brought. The hysteretic laws do so by construction of
// their paths (Walton: e^2 = k1/k2 whatever the maximum; Eqs. 26-27), to round-off. The
// viscoelastic path is a sampled dashpot with jumps at touch and release, whose restitution
// error is at most -ln(e)(1+e) dt/t_c (tests/test_collision.cpp); 1 - e^2 then moves by at
// most 2 e times that (a loose bound: the ledger's ratio is observed within 2e-5).
BOOST_AUTO_TEST_CASE_TEMPLATE(single_contacts_dissipate_one_minus_e2, Model, Models) {
  const auto r = column::run<Model>(config(5e-4));
  const double e = 0.9, h = 1.0 / 200;
  const double tol = std::is_same_v<Model, Viscoelastic> ? 2 * e * (-std::log(e) * (1 + e) * h) : 1e-9;
  for (const auto& c : r.contacts) {
    BOOST_TEST_INFO("contact " << c.index);
    BOOST_CHECK_GE(c.episodes, 1);
    BOOST_CHECK_EQUAL(c.reversals, c.episodes);  // single contacts
    BOOST_CHECK_SMALL(c.dissipated / c.work_in - (1 - e * e), tol);
  }
}

// The energy ledger closes: every joule the grains lose is booked on a contact. (epsilon itself
// is checked against hard spheres below.)
BOOST_AUTO_TEST_CASE_TEMPLATE(energy_balance_closes, Model, Models) {
  for (double gap : {0.0, 1e-6, 2e-5, 5e-4}) {
    const auto r = column::run<Model>(config(gap));
    BOOST_TEST_INFO("gap " << gap);
    BOOST_CHECK_SMALL(r.energy_balance_error, 1e-8);
  }
}

// At l_i = 5e-4 m every contact is a binary collision of two beads (or a bead and the plate) that
// ends before the next begins, so epsilon is that of inelastic hard spheres with restitution e_n,
// computed here event by event (100 collisions). The soft contacts restitute e_n only to the
// integrator's error: measured at dt = t_c/72 and t_c/145, epsilon agrees to 4e-5 (Walton, the
// paper's model) and 0.24 dt/t_c (viscoelastic, first order); we allow 1e-4 and 0.36 dt/t_c.
double hard_sphere_epsilon(const column::Config& c, int& collisions) {
  const int n = c.beads;
  const double R = c.radius, e = c.spec.e_n;
  std::vector<double> z(n), v(n, c.v0);
  for (int k = 0; k < n; ++k) z[k] = R + c.gap + k * (2 * R + c.gap);
  auto ke = [&] { double s = 0; for (double x : v) s += 0.5 * x * x; return s; };
  const double ke0 = ke();
  for (collisions = 0;; ++collisions) {
    double t = 1e300;
    int next = -2;  // -1: bead 0 on the plate, k: beads k-1 and k
    if (v[0] < 0 && (z[0] - R) / -v[0] < t) { t = (z[0] - R) / -v[0]; next = -1; }
    for (int k = 1; k < n; ++k)
      if (v[k] < v[k - 1] && (z[k] - z[k - 1] - 2 * R) / (v[k - 1] - v[k]) < t) {
        t = (z[k] - z[k - 1] - 2 * R) / (v[k - 1] - v[k]);
        next = k;
      }
    if (next == -2) break;
    for (int k = 0; k < n; ++k) z[k] += t * v[k];
    if (next == -1) {
      v[0] = -e * v[0];
    } else {  // equal masses: the centre of mass keeps its velocity, the relative one turns by -e
      const double cm = 0.5 * (v[next] + v[next - 1]), rel = v[next] - v[next - 1];
      v[next] = cm - 0.5 * e * rel;
      v[next - 1] = cm + 0.5 * e * rel;
    }
  }
  return ke() / ke0;
}

BOOST_AUTO_TEST_CASE_TEMPLATE(single_contacts_match_hard_spheres, Model, Models) {
  for (double h : {1.38 / 100, 1.38 / 200}) {
    column::Config c = config(5e-4);
    c.dt = h * c.spec.t_c;
    const auto r = column::run<Model>(c);
    int collisions = 0, episodes = 0;
    const double hard = hard_sphere_epsilon(c, collisions);
    for (const auto& k : r.contacts) episodes += k.episodes;
    BOOST_TEST_INFO("dt = t_c * " << h << ": soft " << r.epsilon << ", hard " << hard);
    BOOST_CHECK_EQUAL(episodes, collisions);
    const double tol = std::is_same_v<Model, Viscoelastic> ? 0.36 * h : 1e-4;
    BOOST_CHECK_SMALL(r.epsilon / hard - 1, tol);
  }
}

// Sec. IV.B: epsilon depends on l_i/(|v_i| t_c) only. All three models have stiffnesses
// m/t_c^2 and dampings m/t_c: in units of t_c and |v_i| t_c the equations are the same, and so
// are the discrete ones when dt/t_c is kept. What is left is round-off, amplified over 1e4 to
// 1e5 steps: we allow 1e-9. The ratios put no contact opening exactly on a step (at a ratio
// that is a multiple of dt/t_c the overlap there is zero up to round-off, and the dashpot's
// jump then opens the contact one step earlier or later depending on the last bit).
BOOST_AUTO_TEST_CASE_TEMPLATE(epsilon_depends_on_gap_ratio_only, Model, Models) {
  for (double ratio : {0.0, 0.0513, 2.0137}) {
    double ref = -1;
    for (auto [v0, t_c] : {std::pair{-0.2, 1e-4}, std::pair{-1.7, 3e-5}, std::pair{-0.01, 2e-3}}) {
      column::Config c = config(ratio * -v0 * t_c);
      c.v0 = v0;
      c.spec.t_c = t_c;
      c.radius = 0.02;
      const double eps = column::run<Model>(c).epsilon;
      if (ref < 0) ref = eps;
      BOOST_TEST_INFO("ratio " << ratio << ", v0 " << v0 << ", t_c " << t_c);
      BOOST_CHECK_CLOSE_FRACTION(eps, ref, 1e-9);
    }
  }
}

// The model's own account of dissipation (force-overlap areas) and the energy the grains lost
// differ by velocity Verlet's energy error: second order for the hysteretic laws (the reversal
// taken at the last sample before the maximum, the kinks), first order for the viscoelastic one
// (its dashpot jumps at touch and release). Measured relative to the initial kinetic energy, over
// six steps t_c/72 .. t_c/377 that put no event at a fixed place in the step (with t_c/dt an
// integer every single contact lasts a whole number of steps and the viscoelastic errors at touch
// and release cancel), at l_i = 0 and 5e-4 m: at most 1.2 (dt/t_c)^2 (Walton; the paper's model
// 0.8) and 0.20 dt/t_c (viscoelastic). We allow 1.5 times that. (Its order, erratic because it
// depends on where maxima fall between samples, is measured on single collisions in
// test_collision.)
BOOST_AUTO_TEST_CASE_TEMPLATE(path_energy_error_is_bounded_by_dt2, Model, Models) {
  const bool visco = std::is_same_v<Model, Viscoelastic>;
  for (double gap : {0.0, 5e-4})
    for (double h : {1.38 / 100, 1.38 / 200, 1.38 / 400, 1.0618 / 100, 1.0618 / 200, 1.0618 / 400}) {
      column::Config c = config(gap);
      c.dt = h * c.spec.t_c;
      const auto r = column::run<Model>(c);
      BOOST_TEST_INFO("gap " << gap << ", dt = t_c * " << h);
      BOOST_CHECK_LE(std::abs(r.path_balance_error), visco ? 1.5 * 0.20 * h : 1.5 * 1.2 * h * h);
    }
}

BOOST_AUTO_TEST_CASE(bad_column_input_is_refused) {
  auto refused = [](column::Config c, const char* opt) {
    try { column::run<Pournin>(c); } catch (const ParameterError& e) {
      BOOST_CHECK(std::string(e.what()).find(opt) == 0);
      return;
    }
    BOOST_ERROR(std::string("accepted bad ") + opt);
  };
  column::Config c = config(0);
  c.v0 = 0.1; refused(c, "--v0");
  c = config(-1e-3); refused(c, "--gap");
  c = config(0); c.beads = 0; refused(c, "--beads");
  c = config(0); c.record = {11}; refused(c, "--record");
  c = config(0); c.spec.alpha = 0.9; refused(c, "--alpha");
  c = config(0); c.dt = 1e-3; refused(c, "--dt");
}

// The paper's model recomputes k(2a) at each unloading; the column reports the largest
// k(2a)/k(1) and the smallest margin 2/(omega_2a dt) seen on 2a. Single contacts (l_i = 5e-4 m):
// exactly the single-contact ratio b = (1 - 2 alpha + alpha e^2)/(e^2 - alpha) (1.306 at e = 0.9,
// alpha = 0.5), which the time-step check resolves. After reloads the gross reading's knees
// come closer to xi: measured up to 10.4 (l_i = 1e-6 m), 8 times the ratio the check assumes;
// at the largest allowed step the margin stays above 1 for both readings at l_i = 0 .. 2e-5
// (measured: 9.4 for the printed reading, its ratio 1.306 throughout; at least 3.9 for the gross
// reading, ratio up to 7.5).
BOOST_AUTO_TEST_CASE_TEMPLATE(k2a_ratio_is_reported, Model, Models) {
  if constexpr (std::is_same_v<Model, Pournin> || std::is_same_v<Model, PourninGross>) {
    const auto p = Model::Params::calibrate(config(0).spec, false);
    const double b = Model::single_contact_k2a_ratio(p.alpha, p.e2n);
    const auto single = column::run<Model>(config(5e-4));
    BOOST_CHECK_CLOSE_FRACTION(single.largest_k2a_ratio, b, 1e-9);
    BOOST_CHECK_CLOSE_FRACTION(single.smallest_k2a_margin, 2.0 / (std::sqrt(b * p.k1n) * single.dt), 1e-9);
    for (double gap : {0.0, 1e-6, 2e-5}) {
      column::Config c = config(gap);
      c.dt = allowed_time_step(Model::critical_time_step(p, false, column::contacts_per_grain(c)));
      const auto r = column::run<Model>(c);
      BOOST_TEST_MESSAGE(Model::name << " gap " << gap << ": largest k2a/k1 " << r.largest_k2a_ratio << ", smallest margin " << r.smallest_k2a_margin);
      BOOST_TEST_INFO(Model::name << " gap " << gap);
      BOOST_CHECK_GE(r.largest_k2a_ratio, b * (1 - 1e-9));
      BOOST_CHECK_GT(r.smallest_k2a_margin, 1.0);
      BOOST_CHECK_EQUAL(r.samples_beyond_k2a_limit, 0);
    }
  } else {
    BOOST_CHECK_EQUAL(column::run<Model>(config(5e-4)).largest_k2a_ratio, 0.0);
  }
}
