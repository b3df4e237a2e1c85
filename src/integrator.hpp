// Integrators: the order in which the simulator's primitives (kick, drift, force evaluation)
// are called. A policy, so that a work-precision study can swap it without touching a loop.
#pragma once

#include <cmath>

#include "../models/common.hpp"

namespace dem {

// Time step of a contact law. Velocity Verlet is linearly stable for omega dt < 2 (the models'
// critical_time_step, 2/omega of their stiffest branch), but a contact switches its force on and
// off between samples, and near that limit a single elastic collision can come out 20 % faster
// at omega dt = 1.3 or 2.5 times faster at 1.9 (measured, tests/test_collision.cpp): a dense
// packing would heat up without bound. We therefore refuse omega dt > 0.3 (a contact of duration
// pi/omega spans at least ~10 steps), where the restitution error of one collision stays within
// 1 % for the hysteretic laws; the viscoelastic one is first order, up to 10 % there (measured,
// allowed_step_error in tests/test_collision.cpp).
inline constexpr double resolved_fraction = 0.15;  // of 2/omega: omega dt <= 0.3

inline double allowed_time_step(double critical) { return resolved_fraction * critical; }

inline void check_time_step(double dt, double critical) {
  const double allowed = allowed_time_step(critical);
  require(std::isfinite(dt) && dt > 0 && dt <= allowed, "--dt", dt,
          "0 < dt <= " + fmt(allowed) + " s (omega dt <= 0.3 on the stiffest branch, so that a contact spans ~10 steps; the linear stability limit is " +
              fmt(critical) + " s)");
}

// Velocity Verlet, kick-drift-kick: v(t+dt/2) = v + dt/2 a(t); x(t+dt) = x + dt v(t+dt/2);
// forces at t+dt; v(t+dt) = v(t+dt/2) + dt/2 a(t+dt). Forces that depend on velocity (the
// viscoelastic dashpot) are evaluated with the predicted v(t) + dt a(t) (Simulator::
// predict_rates), which keeps the scheme second order; the tangential spring increment uses
// the half-step velocity, the one the drift used, so xi_t and the positions move together.
struct VelocityVerlet {
  static constexpr const char* name = "velocity-verlet";
  static constexpr int order = 2;
  template <class Sim>
  static void step(Sim& s) {
    s.kick_drift(s.dt);  // kick(dt/2), drift(dt), predict_rates(dt/2), in one pass
    s.compute_forces_then_kick(0.5 * s.dt);
  }
};

}  // namespace dem
