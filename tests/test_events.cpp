// The event-aware integrator (EventVerlet, src/integrator.hpp) through the whole engine: its
// order on the error envelope over event phases for every model, the targets for the
// viscoelastic model, and the energy ledger closing with it.
#define BOOST_TEST_MODULE events
#include <boost/test/unit_test.hpp>

#include <iostream>

#include "cases/collision/collision.hpp"
#include "cases/column/column.hpp"
#include "models/pournin.hpp"
#include "models/pournin_gross.hpp"
#include "models/viscoelastic.hpp"
#include "models/walton.hpp"

using namespace dem;

namespace {

using Models = std::tuple<Viscoelastic, Walton, Pournin, PourninGross>;

collision::Config config(double n, int j, bool wall, double angle, double mu) {
  collision::Config c;
  c.spec.e_n = 0.9;
  c.spec.e_t = 0.9;  // = e_n and alpha_t = alpha: the paper's model then calibrates e_t too
  c.spec.t_c = 1e-4;
  c.spec.mu = mu;
  c.spec.alpha = 0.5;
  c.speed = 0.2;
  c.angle_deg = angle;
  c.wall = wall;
  // The phase set of cases/accuracy/study.py: dt = t_c/(N + j/16), first touch at the
  // fraction frac(0.5 + 0.618 j) of a step, so touch and release fall everywhere in the step.
  c.dt = c.spec.t_c / (n + j / 16.0);
  c.touch_phase = std::fmod(0.5 + 0.6180339887498949 * j, 1.0);
  return c;
}

// Worst |err| over the 16 phases at each N, and the least-squares order of those envelopes.
struct Envelope {
  std::vector<double> n, worst;
  double order() const {
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    const double k = n.size();
    for (std::size_t i = 0; i < n.size(); ++i) {
      const double x = std::log(n[i]), y = std::log(worst[i]);
      sx += x; sy += y; sxx += x * x; sxy += x * y;
    }
    return -(k * sxy - sx * sy) / (k * sxx - sx * sx);
  }
  double at(double N) const {
    for (std::size_t i = 0; i < n.size(); ++i) if (n[i] == N) return worst[i];
    return NAN;
  }
};

template <class Err>
Envelope envelope(const std::string& what, Err err) {
  Envelope e;
  std::cout << what << ": worst over 16 phases";
  for (double n : {50.0, 100.0, 200.0, 400.0}) {
    double w = 0;
    for (int j = 0; j < 16; ++j) w = std::max(w, std::abs(err(n, j)));
    e.n.push_back(n);
    e.worst.push_back(w);
    std::cout << " " << w;
  }
  std::cout << "  (order " << e.order() << ")\n";
  return e;
}

double duration(const collision::Config& c, auto model) {
  using M = decltype(model);
  if constexpr (std::is_same_v<M, Pournin> || std::is_same_v<M, PourninGross>)
    return Pournin::single_contact_duration(Pournin::Params::calibrate(c.spec));
  else
    return c.spec.t_c;
}

}  // namespace

// Second order for every model, e_n and t_c of the head-on collision between two grains, the
// worst case over event phases. (Plain velocity Verlet: first order for the viscoelastic
// model, whose dashpot jumps at touch and release; tests/test_collision.cpp.)
BOOST_AUTO_TEST_CASE_TEMPLATE(second_order_over_event_phases, Model, Models) {
  const std::string name = Model::name;
  const Envelope en = envelope(name + " event e_n", [](double n, int j) {
    return collision::run<Model, EventVerlet>(config(n, j, false, 0, 0.5)).e_n - 0.9;
  });
  BOOST_TEST_INFO(name << " e_n order " << en.order());
  BOOST_CHECK(std::abs(en.order() - 2) < 0.3);
  const Envelope tc = envelope(name + " event t_c", [](double n, int j) {
    const auto c = config(n, j, false, 0, 0.5);
    return collision::run<Model, EventVerlet>(c).t_c / duration(c, Model{}) - 1;
  });
  BOOST_TEST_INFO(name << " t_c order " << tc.order());
  BOOST_CHECK(std::abs(tc.order() - 2) < 0.3);
}

// A sticky oblique impact on a wall (35 degrees; mu = inf for the viscoelastic model, 1e3 for
// the others: tests/test_collision.cpp says why): e_t second order too, the tangential dashpot
// jumps being treated like the normal one and the first spring increment taken over the time
// in contact.
BOOST_AUTO_TEST_CASE_TEMPLATE(sticky_wall_second_order, Model, Models) {
  const double mu = std::is_same_v<Model, Viscoelastic> ? std::numeric_limits<double>::infinity() : 1e3;
  const Envelope et = envelope(std::string(Model::name) + " event wall e_t", [&](double n, int j) {
    return collision::run<Model, EventVerlet>(config(n, j, true, 35, mu)).e_t - 0.9;
  });
  BOOST_TEST_INFO(Model::name << " e_t order " << et.order());
  BOOST_CHECK(std::abs(et.order() - 2) < 0.3);
}

// The targets, e_n = 0.9, worst case over phases: at most 3.7e-4 at t_c/dt = 50 (10x
// below LAMMPS and LIGGGHTS, measured at 3.6e-3 by cases/accuracy) and 2.5e-5 at 200. Plain
// velocity Verlet misses both (3.3e-3 and 8.8e-4): the check is not loose.
BOOST_AUTO_TEST_CASE(viscoelastic_targets) {
  for (bool wall : {false, true}) {
    const double mu = wall ? std::numeric_limits<double>::infinity() : 0.5;
    const double angle = wall ? 35 : 0;
    const Envelope ev = envelope(std::string("viscoelastic event e_n") + (wall ? " wall" : ""), [&](double n, int j) {
      return collision::run<Viscoelastic, EventVerlet>(config(n, j, wall, angle, mu)).e_n - 0.9;
    });
    BOOST_CHECK_LE(ev.at(50), 3.7e-4);
    BOOST_CHECK_LE(ev.at(200), 2.5e-5);
    const Envelope vv = envelope("viscoelastic verlet e_n", [&](double n, int j) {
      return collision::run<Viscoelastic, VelocityVerlet>(config(n, j, wall, angle, mu)).e_n - 0.9;
    });
    BOOST_CHECK_GT(vv.at(50), 3.7e-4);
    BOOST_CHECK(std::abs(vv.order() - 1) < 0.3);
  }
}

// The energy ledger with the event policy: the weighted samples and the release corrections
// are booked on their own contacts, so KE(0) - KE(end) = sum of contact work to round-off, in
// the column (pairs and the plate wall; contacts opening and closing many times at l_i = 0)
// for every model and gap, at step sizes with events everywhere in the step.
BOOST_AUTO_TEST_CASE_TEMPLATE(energy_ledger_exact, Model, Models) {
  for (double gap : {0.0, 1e-6, 2e-5, 5e-4})
    for (double n : {37.3, 200.0, 611.7}) {
      column::Config c;
      c.gap = gap;
      c.dt = c.spec.t_c / n;
      const auto r = column::run<Model, EventVerlet>(c);
      BOOST_TEST_INFO(Model::name << " gap " << gap << " t_c/dt " << n);
      BOOST_CHECK_SMALL(r.energy_balance_error, 1e-12);
      BOOST_CHECK(r.epsilon > 0 && r.epsilon < 1);
      // and the path ledger (the models' own account) agrees to the integrator's error
      BOOST_CHECK_SMALL(r.path_balance_error, 20.0 / (n * n));
    }
}

// The event state exists only with the policy: velocity Verlet's slots are as lean as before.
BOOST_AUTO_TEST_CASE(event_state_only_with_the_policy) {
  using Lean = Simulator<Viscoelastic, collision::Scene, VelocityVerlet>;
  using Event = Simulator<Viscoelastic, collision::Scene, EventVerlet>;
  using Model = Lean::model_type;
  BOOST_CHECK((std::is_same_v<Lean::SlotState, Slot<Model, true, false>>));
  BOOST_CHECK_GE(sizeof(Event::SlotState), sizeof(Lean::SlotState) + sizeof(EventState));
  BOOST_CHECK(!Lean::events);
  BOOST_CHECK(Event::events);
}
