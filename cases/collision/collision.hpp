// Case "collision": the single-contact experiment of Sec. III.
//
// Two equal grains (or a grain and a wall, --wall) meet at relative speed --speed, the
// relative velocity making --angle degrees with the line of centres, no gravity, no spin.
// We measure what the calibration of Sec. III promises to control:
//
//   e_n = -xi_n'(after) / xi_n'(before),  e_t = -xi_t'(after) / xi_t'(before)   (Eq. 16)
//   t_c = duration of the contact force
//
// The contact starts and ends between two steps. On the free side of each event the grains
// fly in straight lines, so the event time is found exactly by solving |r(t)| = R1 + R2 - x
// on that free flight (x = 0 at the start; at the end x is the overlap at which the model
// stops pushing: 0, or Walton's plastic overlap). t_c is then not rounded to the step.
//
// The scene is placed so that the grains touch at t* = t_c/4 + phase dt with their centres
// along x: the measured start can be checked against t*.
#pragma once

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "../../models/common.hpp"
#include "../../src/keep.hpp"
#include "../../src/simulator.hpp"

namespace dem::collision {

struct Config {
  ContactSpec spec;
  double speed = 0.1;       // m/s
  double angle_deg = 0.0;   // from the normal
  double radius = 0.005;    // m
  double density = 2500.0;  // kg/m^3
  double dt = 0.0;          // 0: t_c / 200
  bool wall = false;
  double touch_phase = 0.37;  // where first touch falls between two steps (fraction of dt)
  bool allow_large_dt = false;  // run beyond the time-step limit, with a warning
};

struct Result {
  double e_n = 0, e_t = 0, t_c = 0;  // measured
  double t_start = 0, t_touch = 0;   // measured and exact first touch
  double overlap_duration = 0;       // until the overlap is back to zero
  double max_overlap = 0;
  double ke_loss_normal = 0;         // 1 - (xi_n' after / before)^2
  Ledger normal, tangential;         // the model's own account (closed contact)
  int reversals = 0;
  bool slid = false;                 // tangential force reached the Coulomb limit
  double u_rotation = 0;             // angle between u_n at start and end (rad)
  // After the contact: each grain's spin (grain 1 is the wall's partner in a wall impact), and
  // the contact-point velocity v_c of Eq. (2) (grain 2 relative to grain 1, or to the wall) in
  // and out, along u_n and u_t = u_n x u_perp of the start and of the end of the contact.
  double omega_out[2][3] = {};  // rad/s, per grain (plain data: the result is kept in restarts)
  int grains = 0;
  double vc_n_in = 0, vc_t_in = 0, vc_n_out = 0, vc_t_out = 0;
  long steps = 0;
  double dt = 0;
};

struct Scene : SceneTraits {
  static constexpr bool walls = true;
  using Neighbours = AllPairs;
};

// Smallest tau >= 0 with |r + s tau v| = D, s = +1 forward, -1 backward in time.
inline double flight_time(const Vec3& r, const Vec3& v, double D, double s) {
  const double a = v.squaredNorm(), b = s * r.dot(v), c = r.squaredNorm() - D * D;
  if (a == 0) return 0.0;
  const double disc = std::max(b * b - a * c, 0.0);
  return (-b - std::sqrt(disc)) / a;
}

// Integrator: VelocityVerlet (default) or EventVerlet (src/integrator.hpp).
template <class Model, class Integrator = VelocityVerlet, class Hook = NoHook>
Result run(const Config& cfg, Hook&& hook = {}) {
  const ContactSpec& sp = cfg.spec;
  typename Model::Params params = Model::Params::calibrate(sp);
  const double dt = cfg.dt == 0.0 ? sp.t_c / 200.0 : cfg.dt;
  require(cfg.speed > 0 && std::isfinite(cfg.speed), "--speed", cfg.speed, "speed > 0 (m/s)");
  require(cfg.angle_deg >= 0 && cfg.angle_deg < 90, "--angle", cfg.angle_deg,
          "0 <= angle < 90 (degrees from the normal)");
  require(cfg.radius > 0 && std::isfinite(cfg.radius), "--radius", cfg.radius, "radius > 0 (m)");
  require(cfg.density > 0 && std::isfinite(cfg.density), "--density", cfg.density,
          "density > 0 (kg/m^3)");
  require(cfg.touch_phase >= 0 && cfg.touch_phase < 1, "--touch-phase", cfg.touch_phase,
          "0 <= touch_phase < 1 (fraction of a step)");
  check_time_step(dt, Model::critical_time_step(params, true), cfg.allow_large_dt);
  cap_unloading_slope(params, dt, 1);
  // Round-off: an overlap scale ~V t_c/pi, V the fastest grain (speed/2 for a pair, in the
  // centre-of-mass frame), against 2^16 ulps of the largest coordinate (3 R for a pair: grain 2
  // at 2 R; 2 R at a wall): the robust runs' criterion (src/run_control.hpp), checked here
  // first so that the message names the option out of the ordinary (--t-c if even 0.1 m/s
  // would not resolve it, --speed otherwise). At the limit rounding moves e_n by 2e-5.
  {
    const double X = (cfg.wall ? 2.0 : 3.0) * cfg.radius, need = resolved_overlap(X), tau = sp.t_c / pi;
    const double share = cfg.wall ? 1.0 : 0.5;
    if (!(share * cfg.speed * tau >= need)) {
      const std::string why = " (overlaps ~" + std::string(cfg.wall ? "speed " : "speed/2 ") + "t_c/pi = " + fmt(share * cfg.speed * tau) +
                              " m must span 2^16 ulps of the coordinates, ~" + fmt(X) + " m: " + fmt(need) +
                              " m; below that rounding sets the restitution)";
      if (!(share * 0.1 * tau >= need))
        require(false, "--t-c", sp.t_c, "t_c >= " + fmt(pi * need / (share * cfg.speed)) + " s at --speed " + fmt(cfg.speed) + why);
      require(false, "--speed", cfg.speed, "speed >= " + fmt(need / (share * tau)) + " m/s at --t-c " + fmt(sp.t_c) + why);
    }
  }

  Simulator<Model, Scene, Integrator> sim(params, dt);
  const double R = cfg.radius, m = cfg.density * 4.0 / 3.0 * pi * R * R * R;
  const double th = cfg.angle_deg * pi / 180.0;
  // Velocity of grain 2 relative to grain 1 (or to the wall), approaching along -x.
  const Vec3 v_rel(-cfg.speed * std::cos(th), cfg.speed * std::sin(th), 0.0);
  const double t_touch = 0.25 * sp.t_c + cfg.touch_phase * dt;
  if (cfg.wall) {
    sim.walls.push_back(Wall{Vec3::Zero(), Vec3::UnitX(), 4 * R});
    sim.particles.add(Vec3(R, 0, 0) - t_touch * v_rel, R, m, v_rel);
  } else {
    const Vec3 v1 = -0.5 * v_rel, v2 = 0.5 * v_rel;  // centre-of-mass frame, equal masses
    sim.particles.add(Vec3::Zero() - t_touch * v1, R, m, v1);
    sim.particles.add(Vec3(2 * R, 0, 0) - t_touch * v2, R, m, v2);
  }
  auto rel_pos = [&] {  // centre of grain 2 relative to grain 1, or to its foot on the wall
    return cfg.wall ? Vec3(sim.particles.x[0]) : Vec3(sim.particles.x[1] - sim.particles.x[0]);
  };
  auto rel_vel = [&] {
    return cfg.wall ? Vec3(sim.particles.v[0]) : Vec3(sim.particles.v[1] - sim.particles.v[0]);
  };
  auto contact_vel = [&](const Vec3& u) {  // Eq. (2)
    const auto& p = sim.particles;
    if (cfg.wall) return contact_velocity(u, Vec3::Zero(), p.v[0], Vec3::Zero(), p.w[0], 0, R);
    return contact_velocity(u, p.v[0], p.v[1], p.w[0], p.w[1], R, R);
  };
  auto contacts = [&]() -> const auto& { return cfg.wall ? sim.wall_contacts() : sim.pair_contacts(); };
  auto closed = [&]() -> const auto& { return cfg.wall ? sim.closed_wall_contacts() : sim.closed_pairs(); };
  // Distance along which the free flight is solved: centre distance, or height over the wall.
  auto event_time = [&](double reach, double s) {
    const Vec3 r = rel_pos(), v = rel_vel();
    if (cfg.wall) return s > 0 ? (r.x() - reach) / -v.x() : (r.x() - reach) / v.x();
    return flight_time(r, v, reach, s);
  };
  const double reach0 = cfg.wall ? R : 2 * R;

  const Vec3 u0 = Vec3::UnitX(), up = Vec3::UnitZ();  // u_perp: normal to the plane of motion
  const Vec3 vc0 = contact_vel(u0);
  Result res;
  res.t_touch = t_touch;
  res.dt = dt;
  bool started = false, released = false, over = false;
  Vec3 u_end = u0;
  // A guard against runs that never end: 50 t_c of contact force, or twice the model's own
  // single-contact duration where it has one (the paper's model: t_c/2 + t_a + t_b, 354 t_c at
  // e_n = 0.001). Once the force is released the grains fly apart force-free, however long that
  // takes (Walton's plastic overlap closes 2 t_c (1 - e)/(pi e) later: 636 t_c at e_n = 0.001).
  double longest = 50.0 * sp.t_c;
  if constexpr (requires { Model::single_contact_duration(params); })
    longest = std::max(longest, 2.0 * Model::single_contact_duration(params));
  const long max_steps = static_cast<long>(longest / dt) + 1000;
  // What a restart must carry besides the simulator; the hook is called once the step's
  // bookkeeping is done, so that a checkpoint holds all of it.
  cli::keep(hook, "result", res);
  cli::keep(hook, "started", started);
  cli::keep(hook, "released", released);
  cli::keep(hook, "over", over);
  cli::keep(hook, "u_end", u_end);
  hook(sim);
  while (!over) {
    if (sim.steps > max_steps) {
      const bool receding = cfg.wall ? rel_vel().x() > 0 : rel_pos().dot(rel_vel()) > 0;
      if (!(released && receding))
        throw std::runtime_error("the grains did not separate within " + fmt(longest / sp.t_c) + " t_c");
    }
    if (!started) {  // free flight so far: if the contact opens during this step, it opens at
      const double t_open = sim.time + event_time(reach0, +1.0);
      sim.step();
      if (!contacts().empty()) { started = true; res.t_start = t_open; }
      hook(sim);
      continue;
    }
    sim.step();
    if (sim.steps % 1024 == 0) sim.require_finite();
    if (!released) {
      const bool open = !contacts().empty();
      double release = 0.0;
      if (open) {
        const auto& c = contacts()[0];
        res.max_overlap = std::max(res.max_overlap, c.overlap);
        release = Model::release_overlap(params, c.normal, c.m_eff);
        res.slid = res.slid || c.tangential.state.branch == Branch::sliding;
      }
      if (!open || (release > 0 && contacts()[0].overlap <= release)) {
        released = true;  // the force is gone; fly back to where it went
        const double tau = event_time(reach0 - release, -1.0);
        res.t_c = sim.time - tau - res.t_start;
        if (!cfg.wall) u_end = (rel_pos() - tau * rel_vel()).normalized();
      }
    }
    if (released && !closed().empty()) {
      const auto& c = closed()[0];
      res.normal = c.normal.ledger;
      res.reversals = c.normal.reversals;
      res.tangential = c.tangential.state.ledger;
      res.overlap_duration = sim.time - event_time(reach0, -1.0) - res.t_start;
      over = true;
    }
    hook(sim);
  }
  sim.require_finite();
  // After the contact the grains fly freely: their velocities are the "after" of Eq. (16),
  // with xi_n' = -v_c.u_n and xi_t' = -v_c.u_t, u_t = u_n ^ u_perp (Sec. III).
  const double xin_before = cfg.speed * std::cos(th), xin_after = -rel_vel().dot(u_end);
  res.e_n = -xin_after / xin_before;
  res.ke_loss_normal = 1.0 - res.e_n * res.e_n;
  const double xit_before = -vc0.dot(u0.cross(up));
  const double xit_after = -contact_vel(u_end).dot(u_end.cross(up));
  res.e_t = xit_before != 0 ? -xit_after / xit_before : 0.0;
  res.u_rotation = std::acos(std::clamp(u0.dot(u_end), -1.0, 1.0));
  res.grains = static_cast<int>(sim.particles.size());
  for (int k = 0; k < res.grains; ++k)
    for (int a = 0; a < 3; ++a) res.omega_out[k][a] = sim.particles.w[k][a];
  const Vec3 vc1 = contact_vel(u_end);
  res.vc_n_in = vc0.dot(u0);
  res.vc_t_in = vc0.dot(u0.cross(up));
  res.vc_n_out = vc1.dot(u_end);
  res.vc_t_out = vc1.dot(u_end.cross(up));
  res.steps = sim.steps;
  return res;
}

}  // namespace dem::collision
