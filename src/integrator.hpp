// Integrators: the order in which the simulator's primitives (kick, drift, force evaluation)
// are called. A policy, so that a work-precision study can swap it without touching a loop.
#pragma once

#include <cmath>
#include <cstdio>

#include <algorithm>
#include <cstdint>
#include <limits>
#include <string>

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

// Scenes (README, "Stability"). A scene of linear contacts has M x'' + K x = 0 with
// K = sum over contacts c of K_c, each K_c acting on the two grains of c only. With y = M^(1/2) x,
// y.A y = sum_c y_c.A_c y_c <= sum_c ||A_c|| |y_c|^2 (A = M^(-1/2) K M^(-1/2), y_c the two
// grains' part of y), and ||A_c|| is the contact's own omega_c^2 = k_c/m_eff,c (normal; the
// tangential one k_t/m_t, its own mode). Collecting per grain:
//   omega_max^2 <= max over grains i of sum over the contacts of i of omega_c^2.
// Every model stores its stiffness per unit effective mass, so omega_c^2 is the same for every
// pair, whatever the masses: omega_max^2 <= n kappa, n the largest number of simultaneous
// contacts of a grain, kappa the model's stiffest omega_c^2. The bound is reached: a long chain
// (interior grains, n = 2: 2 kappa, i.e. sqrt 2 times a single contact's frequency), a grain
// between two walls, a light grain between heavy ones or against a wall (mass ratio -> inf: each
// contact has m_eff -> m_light, both push on the light grain: 2 kappa). Mass ratios therefore
// do not tighten it. The models take n as `contacts` in critical_time_step; scenes check
// omega_max dt <= 0.3 with it. n: 1 for one collision, 2 for the column (a bead touches the
// bead below and the one above, the lowest one the plate); 12 bounds equal spheres in 3D (the
// kissing number), more with walls or polydispersity.
//
// The 3D scenes do not know n in advance, so they measure it: Gershgorin's bound on the rows of
// A, with the actual masses. A contact of grains i and j (k_c = kappa m_eff) adds to row i
//   k_c/m_i + k_c/sqrt(m_i m_j) = kappa (m_j + sqrt(m_i m_j))/(m_i + m_j) = kappa share(m_i/m_j),
// share(rho) = (1 + sqrt rho)/(1 + rho): 1 for equal grains, at most 1.207 (at rho = 0.172,
// i lighter), -> 0 for a heavy grain (a projectile with hundreds of light neighbours loads its
// row little); a wall contact adds 1. A grain's load is the sum over its contacts, and
// omega_max^2 <= kappa max over grains of the load (Simulator::scene_bound). The scenes then
// require dt <= scene_fraction * critical_time_step(p, tangential, load): half the linear limit
// of the bound, because the 1000-bead column (n = 2 reached by every bead) failed at 0.8 - 0.95
// of it after 3000 steps from contacts that reopen and close again (README, "Stability"). This
// is a check on stability, next to the single contact's resolution (omega dt <= 0.3, checked
// before the run): the settled benchmark bed's largest load is 9, and the bound binds before
// the resolution only above about 11.
inline constexpr double scene_fraction = 0.5;
inline double load_share(double m_i, double m_j) {
  return m_i + m_j > 0 ? (m_j + std::sqrt(m_i * m_j)) / (m_i + m_j) : 1.0;
}
// The most contacts a sphere of radius r_max can have with spheres of radius >= r_min that do
// not overlap each other: each neighbour, shrunk to r_min along its contact normal, hides a cap
// of half-angle asin(r_min/(r_max + r_min)) of the directions, and the caps do not overlap
// (area 2 pi (1 - cos) each of 4 pi): 14 for equal spheres (the kissing number is 12). Before a
// run, where contacts are not known yet (the LAMMPS adapter), this times the largest share of
// the masses present, plus the walls a grain can touch, bounds the load.
inline int contacts_bound(double r_min, double r_max) {
  const double s = r_min / (r_min + r_max);
  return static_cast<int>(std::floor(2.0 / (1.0 - std::sqrt(1.0 - s * s)) + 1e-9));
}
inline double largest_share(double m_min, double m_max) {  // over mass ratios in [m_min/m_max, m_max/m_min]
  const double rho_min = m_max > 0 ? m_min / m_max : 1.0, rho_star = 3.0 - 2.0 * std::sqrt(2.0);
  const double rho = std::max(rho_min, std::min(1.0, rho_star));
  return (1.0 + std::sqrt(rho)) / (1.0 + rho);
}
// The load bound before a run: neighbours of the radii present, times the largest share of the
// masses present, plus the walls a grain can touch at once.
inline double scene_load_bound(double r_min, double r_max, double m_min, double m_max, int walls) {
  return contacts_bound(r_min, r_max) * largest_share(m_min, m_max) + walls;
}
// The paper's model (models/pournin.hpp, plan): its 2a slope, which grows without bound as an
// unloading's knee nears xi, is capped at the slope whose scene mode (`contacts` of them on a
// grain) the step takes at omega sqrt(contacts) dt = 2 cap_fraction, 0.9 of the linear limit:
// a guard against the instability itself, not a margin (a capped unloading gives back more than
// its target: a cap at half the limit moved the column's epsilon by 4 % at 4x the allowed step,
// this one by 0.15 %). At a scene's allowed step the cap is (cap_fraction/0.15)^2 = 36 times
// the single-contact slope the check resolves; other models have no such parameter.
inline constexpr double cap_fraction = 0.9;
template <class P>
void cap_unloading_slope(P& p, double dt, double contacts) {
  if constexpr (requires { p.k2a_cap; p.k1n; p.k1t; }) {
    const double k_max = (2 * cap_fraction / dt) * (2 * cap_fraction / dt) / contacts;  // per unit m_eff
    p.k2a_cap = k_max / std::max(p.k1n, p.k1t);
  }
}

// Before the run: dt against the bound of a load (ParameterError naming --dt).
inline void check_scene_time_step(double dt, double critical_at_load, double load, const std::string& load_from) {
  require(dt <= scene_fraction * critical_at_load, "--dt", dt,
          "dt <= " + fmt(scene_fraction * critical_at_load) + " s, half the stability limit of the scene's stiffest mode (a grain load of " +
              fmt(load) + " contacts, " + load_from + ")");
}

// What a 3D case reports of the bound over its run (plain data: restart files carry it).
struct SceneStability {
  double largest_load = 0, smallest_margin = std::numeric_limits<double>::infinity();  // allowed_dt/dt
  double largest_stiffness_excess = 1;  // the paper's 2a over the slope the step check assumes
  template <class Bound>
  void add(const Bound& b, double dt) {
    largest_load = std::max(largest_load, b.load);
    smallest_margin = std::min(smallest_margin, b.allowed_dt / dt);
    largest_stiffness_excess = std::max(largest_stiffness_excess, b.stiffness_excess);
  }
};

// allow_large (the cases' --allow-large-dt, for stability studies): a step beyond the limit
// runs, with a one-line warning on stderr giving the factor; dt must still be finite and > 0.
inline void check_time_step(double dt, double critical, bool allow_large = false, int contacts = 1) {
  const double allowed = allowed_time_step(critical);
  const std::string where = contacts > 1 ? " of a grain's " + std::to_string(contacts) + " contacts" : "";
  if (allow_large && std::isfinite(dt) && dt > allowed) {
    std::fprintf(stderr,
                 "warning: --dt = %s is %.3g times the allowed step %s s (%.3g times the linear stability limit); "
                 "running anyway (--allow-large-dt): results may be meaningless\n",
                 fmt(dt).c_str(), dt / allowed, fmt(allowed).c_str(), dt / critical);
    return;
  }
  require(std::isfinite(dt) && dt > 0 && dt <= allowed, "--dt", dt,
          "0 < dt <= " + fmt(allowed) + " s (omega dt <= 0.3 on the stiffest branch" + where +
              ", so that a contact spans ~10 steps; the linear stability limit is " + fmt(critical) + " s)");
}

// Round-off. A contact whose largest overlap spans few units in the last place (ulps) of the
// coordinates is not resolved: xi_n = R1 + R2 - |x2 - x1| is then a few ulps, rounded at every
// step, and a collision restitutes what the rounding gives (at --speed 1e-12 m/s, R = 5 mm:
// e_n = 0.896 for a target of 0.9, silently). Like the robust runs' check on --t-c
// (src/run_control.hpp), an overlap must span 2^16 ulps of the largest coordinate: at that
// scale the relative rounding of xi_n is 2^-16 = 1.5e-5 per step. Returns the smallest overlap
// scale that passes.
inline double resolved_overlap(double largest_coordinate) {
  return std::ldexp(largest_coordinate * std::ldexp(1.0, -52), 16);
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

namespace dem {

// Event-aware velocity Verlet: velocity Verlet, plus a treatment of the step in which a contact
// starts or ends.
//
// Why. Velocity Verlet delivers to a contact the impulse sum_n dt F(t_n): the midpoint rule of
// the cells [t_n - dt/2, t_n + dt/2]. Inside the contact that is second order. A contact that
// starts at t* and ends at t_r inside steps covers only part of its first and last cell, but
// each counts whole: an impulse error of up to dt/2 times the force there. A force that is
// continuous in time (Walton's, the paper's: zero at touch and at release) makes that O(dt^2);
// the viscoelastic dashpot jumps to c v at touch and from c xi' at release, so its restitution
// is first order, with a coefficient set by where the events fall in the step.
//
// The rule. Each contact's sample F_n is weighted by the part of its cell spent in contact,
// and the force is taken linear over that part (F' from the neighbouring sample):
//   first sample n1 (t* in (t_{n1} - dt, t_{n1}], s = (t_{n1} - t*)/dt in [0, 1]):
//       the cell is [t*, t_{n1} + dt/2]: weight w = 1/2 + s, plus the slope term
//       dt^2 F' (1/4 - s^2)/2, added at the next sample as (F_{n1+1} - F_{n1}) (1/8 - s^2/2);
//   samples in between: weight 1 (the midpoint rule, second order);
//   last sample n2 (t_r in [t_{n2}, t_{n2} + dt), r = (t_r - t_{n2})/dt): the cell is
//       [t_{n2} - dt/2, t_r]: weight 1/2 + r, plus dt^2 F' (r^2 - 1/4)/2, F' from
//       F_{n2} - F_{n2-1}.
// Both boundary rules are exact for a force linear in time, so each event costs O(dt^3) of
// impulse instead of O(dt^2) (a constant force over the partial cell would leave an error
// F' dt^2 (1/4 - s^2)/2 that jumps by F' dt^2/2 when the event crosses a sample: a sawtooth in
// the phase, measured at 1.6e-3 on e_n at t_c/dt = 50 before the slope terms were added).
// Positions stay second order (an impulse is displaced by at most one step). The tangential
// spring of the first sample moves over s dt, the time in contact, not dt.

// The event times, to second order from the free flight. Between two samples the grains drift
// at the half-step velocities v_{n+1/2}, which the drift used and which are still in v when the
// forces are evaluated: the separation d(t) = d_{n+1} - (t_{n+1} - t) dv is Verlet's own
// trajectory over the step (no force acts on the free side of the event, and the contact's own
// force only bends the path by O(dt^2 F/m), hence O(dt^2) in the event time). The event is
// where |d| = R_i + R_j (a wall: where the height is R), solved backwards from t_{n+1}:
//   sigma = t_{n+1} - t_event, the smaller root of |d - sigma dv|^2 = (R_i + R_j)^2 in [0, dt].
// At touch this needs only the current positions and velocities. At release it is known one
// sample late: at t_{n2+1} the overlap is gone and sample n2 has been applied with weight 1;
// with r = 1 - sigma/dt, what it misses is (1/2 - sigma/dt) F_{n2} + (F_{n2} - F_{n2-1})
// (r^2 - 1/4)/2 (a contact of a single sample: the first term only, the same formula). That
// is exchanged as the contact's force at t_{n2+1}: the contact stays in its slot one more
// sample ("released", its law already brought back to zero overlap) and closes at the next
// evaluation.
//
// The energy ledger stays exact: it books -h f.v_c on the force each slot actually exchanged,
// weighted or not, so the release correction is booked on its own contact like any force.
// Per-slot data (EventState, 56 bytes: two forces, s, the phase) exist only with this
// policy (Simulator's `events` trait; SlotState gains an EventState member); with plain
// velocity Verlet they are not compiled in.
struct EventVerlet {
  static constexpr const char* name = "event-verlet";
  static constexpr int order = 2;
  static constexpr bool event_aware = true;
  template <class Sim>
  static void step(Sim& s) {
    VelocityVerlet::step(s);
  }
};

// Whether an integrator asks the slot loop for the event treatment.
template <class I>
constexpr bool event_aware() {
  if constexpr (requires { I::event_aware; }) return I::event_aware; else return false;
}

// Per contact, with EventVerlet only: the last sample's force and its change since the one
// before (unweighted, as the law gave them), the part s of the touch step spent in contact,
// and where the contact is in its life.
struct EventState {
  Vec3 f = Vec3::Zero();   // F_n of the last sample
  Vec3 df = Vec3::Zero();  // F_n - F_{n-1} (zero after the first sample)
  float s = 0.0f;          // touch: (t_{n1} - t*)/dt (float: 6e-8 of one sample's impulse)
  std::uint8_t phase = 0;
  static constexpr std::uint8_t inside = 0, touched = 1, second = 2, released = 3;
};

// sigma = t_now - t_event of the free flight d(t_now - sigma) = d - sigma dv reaching |.| =
// reach, the root in [0, h]: inside (c < 0) the only positive root, outside the smaller one.
// Written without cancellation; an ill-posed flight (no relative motion) gives h inside (the
// contact was there all along) and 0 outside.
inline double event_lag(double dd, double dv2, double c, double h) {
  const double q = std::sqrt(std::max(dd * dd - dv2 * c, 0.0));
  double sigma;
  if (c < 0) sigma = -c / (q - dd);      // q > |dd|: positive
  else sigma = c / (dd + q);             // separating: dd > 0
  if (!(sigma >= 0)) sigma = c < 0 ? h : 0.0;  // also NaN
  return std::min(sigma, h);
}

}  // namespace dem
