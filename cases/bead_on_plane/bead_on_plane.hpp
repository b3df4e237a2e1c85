// Case "bead_on_plane": Fig. 6. One bead under gravity, initially tangent to a horizontal
// plane and at rest, sinks into the plane until the contact force carries its weight.
//
// What each model does here (derivations in the README, "The bead on a plane"):
//  - viscoelastic: the damped oscillator m xi'' + c xi' + k xi = m g from xi = xi' = 0, so
//      xi(t) = (mg/k) [1 - exp(-g t)(cos w t + (g/w) sin w t)],  g = c/2m, w^2 = k/m - g^2,
//    never leaving the contact, settling at mg/k;
//  - Walton: loading along k1 to xi_1 = 2mg/k1 (force 2mg), then the bead oscillates for ever
//    on the elastic line of slope k2 between xi_1 - 2mg/k2 (force 0) and xi_1 (force 2mg):
//    that line is elastic, nothing is dissipated, the bead never settles;
//  - the paper's model: not what Fig. 6 shows. After a rebound on 2b the bead reloads at
//    k(1), and Eq. (27) then puts the next knee on the reversal point: the unloading retraces
//    the reloading line and nothing is dissipated. The bead falls into an undamped cycle (exact
//    at alpha = 1/2, tests/test_bead_on_plane.cpp) and never settles: there is no t_e.
//  - the paper's model, gross reading (pournin_gross): each rebound gives back only e^2 of its
//    new work, so rebounds shrink until every unloading drops to 2b; each drop-and-reload from
//    rest multiplies the distance to x = mg/(alpha k1) by (1 - 2 alpha), and the bead rests on
//    2b there, soonest near alpha = 1/2 (docs/pournin_gross.md, tests/test_gross.cpp).
// t_e is the time after which |phi/(mg) - 1| stays below --tolerance for the rest of the run.
#pragma once

#include <cmath>
#include <limits>
#include <vector>

#include "../../models/common.hpp"
#include "../../src/integrator.hpp"
#include "../../src/keep.hpp"
#include "../../src/simulator.hpp"

namespace dem::bead_on_plane {

struct Config {
  double mass = 0.188, radius = 0.018, g = 9.81;
  ContactSpec spec{0.9, 0.9, 1e-4, 0.5, 0.5};
  double dt = 0.0;          // 0: t_c / 200
  double duration = 0.05;   // s of simulated time (500 t_c by default)
  double tolerance = 1e-3;  // on |phi/(mg) - 1|
  int sample_every = 1;     // keep every n-th step of the overlap history
};

struct Sample {
  double time, overlap, force;
};

struct Result {
  bool settled = false;
  double t_e = std::numeric_limits<double>::quiet_NaN();
  double final_overlap = 0, final_force_over_weight = 0;
  // Over the last 10% of the run: mean overlap and peak-to-peak range of overlap and force.
  double late_mean_overlap = 0, late_overlap_range = 0, late_force_range = 0;
  double energy_balance_error = 0;  // with gravity's work
  int reversals = 0, clamped = 0;
  long steps = 0;
  double dt = 0;
  std::vector<Sample> history;
};

struct Scene : SceneTraits {
  static constexpr bool rotation = false;
  static constexpr bool tangential = false;
  static constexpr bool gravity = true;
  static constexpr bool walls = true;
  static constexpr bool energy_ledger = true;
  using Neighbours = NoPairs;
};

inline void validate(const Config& c) {
  require(c.mass > 0 && std::isfinite(c.mass), "--mass", c.mass, "mass > 0 (kg)");
  require(c.radius > 0 && std::isfinite(c.radius), "--radius", c.radius, "radius > 0 (m)");
  require(c.g > 0 && std::isfinite(c.g), "--gravity", c.g, "gravity > 0 (m/s^2)");
  require(c.duration > 0 && std::isfinite(c.duration), "--duration", c.duration, "duration > 0 (s)");
  require(c.tolerance > 0 && c.tolerance < 1, "--tolerance", c.tolerance, "0 < tolerance < 1");
  require(c.sample_every >= 1, "--sample-every", c.sample_every, "sample_every >= 1");
}

template <class Model, class Hook = NoHook>
Result run(const Config& cfg, Hook&& hook = {}) {
  validate(cfg);
  typename Model::Params params = Model::Params::calibrate(cfg.spec, false);
  const double dt = cfg.dt == 0.0 ? cfg.spec.t_c / 200.0 : cfg.dt;
  check_time_step(dt, Model::critical_time_step(params, false));
  cap_unloading_slope(params, dt, 1);

  Simulator<Model, Scene> sim(params, dt);
  sim.gravity = Vec3(0, 0, -cfg.g);
  sim.walls.push_back(Wall{Vec3::Zero(), Vec3::UnitZ(), 3 * cfg.radius});
  sim.particles.add(Vec3(0, 0, cfg.radius), cfg.radius, cfg.mass);

  Result res;
  res.dt = dt;
  const double weight = cfg.mass * cfg.g;
  const long n = static_cast<long>(std::ceil(cfg.duration / dt));
  const long late = n - n / 10;
  // The running state, plain data: a checkpoint carries it (cli::keep), a restart resumes it.
  struct Running {
    double last_violation = 0.0;
    double lo_x = 1e300, hi_x = -1e300, lo_f = 1e300, hi_f = -1e300, sum_x = 0;
    int reversals = 0, clamped = 0;
    double final_overlap = 0, final_force_over_weight = 0;
  } st;
  cli::keep(hook, "running", st);
  cli::keep(hook, "history", res.history);
  hook(sim);  // on --restart: the saved state (step k = sim.steps done)
  for (long k = sim.steps + 1; k <= n; ++k) {
    sim.step();
    if (k % 1024 == 0) sim.require_finite();
    const auto& cs = sim.wall_contacts();
    const double xi = cs.empty() ? 0.0 : cs[0].overlap, phi = cs.empty() ? 0.0 : cs[0].normal_force;
    if (std::abs(phi / weight - 1.0) > cfg.tolerance) st.last_violation = sim.time;
    if (k % cfg.sample_every == 0) res.history.push_back({sim.time, xi, phi});
    if (k > late) {
      st.lo_x = std::min(st.lo_x, xi); st.hi_x = std::max(st.hi_x, xi); st.sum_x += xi;
      st.lo_f = std::min(st.lo_f, phi); st.hi_f = std::max(st.hi_f, phi);
    }
    if (!cs.empty()) {
      st.reversals = cs[0].normal.reversals;
      if constexpr (requires { cs[0].normal.clamped_chord; })
        st.clamped = cs[0].normal.clamped_chord + cs[0].normal.clamped_drop;
    }
    st.final_overlap = xi;
    st.final_force_over_weight = phi / weight;
    hook(sim);  // after the step's bookkeeping: a checkpoint holds all of it
  }
  res.reversals = st.reversals;
  res.clamped = st.clamped;
  res.final_overlap = st.final_overlap;
  res.final_force_over_weight = st.final_force_over_weight;
  sim.require_finite();
  res.settled = st.last_violation < 0.9 * sim.time;  // held for the last 10% at least
  if (res.settled) res.t_e = st.last_violation;
  res.late_mean_overlap = st.sum_x / double(n - late);
  res.late_overlap_range = st.hi_x - st.lo_x;
  res.late_force_range = (st.hi_f - st.lo_f) / weight;
  // Gravity's work = kinetic energy + work done on the contact (energy ledger), relative to
  // the potential energy released, m g xi.
  res.energy_balance_error =
      (sim.gravity_work() - sim.kinetic_energy() - sim.contact_work()) / (weight * res.final_overlap + 1e-300);
  res.steps = sim.steps;
  return res;
}

}  // namespace dem::bead_on_plane
