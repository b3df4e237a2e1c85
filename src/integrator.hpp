// Integrators: the order in which the simulator's primitives (kick, drift, force evaluation)
// are called. A policy, so that a work-precision study can swap it without touching a loop.
#pragma once

#include <cmath>

#include "../models/common.hpp"

namespace dem {

// Refuse a step beyond the stability limit of the model's stiffest branch (the models'
// critical_time_step) rather than let the run blow up into NaN.
inline void check_time_step(double dt, double limit) {
  require(std::isfinite(dt) && dt > 0 && dt < limit, "--dt", dt,
          "0 < dt < " + fmt(limit) + " s (velocity Verlet stability limit 2/omega of the stiffest branch)");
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
    s.kick(0.5 * s.dt);
    s.drift(s.dt);
    s.predict_rates(0.5 * s.dt);
    s.compute_forces();
    s.kick(0.5 * s.dt);
  }
};

}  // namespace dem
