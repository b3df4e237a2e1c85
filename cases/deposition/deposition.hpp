// Case "deposition": a granular bed rained under gravity into a box and left to settle.
//
// N spheres, radii uniform in R (1 +- spread), start on a loose jittered lattice (spacing 1.2
// of the largest diameter, small random velocities) above a floor at z = 0, in a box of side
// --width, periodic sideways (default) or closed by four walls (--side-walls). They fall, pile
// up and settle; the run stops when the kinetic energy (translation and rotation) falls below
// --settle-ke times N m g d (m and d of the mean grain), checked every 100 steps once the
// top of the lattice has had time to fall, or at --max-time (then `settled` is false: with the
// paper's printed model, for one, a grain resting on others need not come to rest; README).
//
// It writes the bed (OUT/bed.data, LAMMPS data format: the file `impact` and the benchmark
// read, and LAMMPS or LIGGGHTS too), the kinetic energy against time (OUT/kinetic_energy.csv),
// and reports
//   packing_fraction  solid fraction of the bulk: the slab from 4 mean diameters above the
//                     floor to 4 below the surface (the height under which 99% of the grains'
//                     volume lies), each sphere cut exactly by the slab's planes
//   coordination      contacts per grain, 2 (grain-grain contacts) + (grain-wall) over N, and
//                     the same in the bulk slab, and the fraction of grains without contact
//   settling_time     the time the kinetic-energy criterion was met
//   max_overlap       the largest overlap over the smaller radius at the end, against the
//                     static estimate (weight of the bed per bottom grain over the loading
//                     stiffness scale m (pi/t_c)^2)
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "../../models/common.hpp"
#include "../../src/bed.hpp"
#include "../../src/keep.hpp"
#include "../../src/simulator.hpp"

namespace dem::deposition {

struct Config {
  long grains = 10000;
  double radius = 0.5e-3;    // mean radius (m)
  double spread = 0.1;       // radii uniform in radius * [1 - spread, 1 + spread]
  double density = 2500;     // kg/m^3
  double width = 0;          // box side (m); 0: 25 mean diameters
  bool side_walls = false;   // four walls instead of periodic sides
  ContactSpec spec{0.9, 0.9, 1e-4, 0.5, 0.5};
  double dt = 0;             // 0: t_c / 50
  double settle_ke = 1e-5;   // of N m g d
  double max_time = 1.0;     // s
  double g = 9.81;
  long seed = 1;
};

struct Result {
  bool settled = false;
  double settling_time = 0, end_time = 0;
  long steps = 0, builds = 0;
  double kinetic_energy = 0, ke_scale = 0;  // at the end; N m g d
  double packing_fraction = 0, bulk_from = 0, bulk_to = 0, surface = 0;
  double coordination = 0, coordination_bulk = 0, no_contact_fraction = 0;
  double max_overlap_ratio = 0, static_overlap_ratio = 0;
  SceneStability stability;  // the scene's time-step bound, looked at every 100 steps
  std::size_t grains_kept = 0, outside_box = 0, pair_contacts = 0, wall_contacts = 0;
  Bed bed;
  std::vector<std::pair<double, double>> ke_history;  // (t, KE)
};

template <bool Periodic>
struct Scene : SceneTraits {
  static constexpr bool gravity = true;
  static constexpr bool walls = true;
  static constexpr std::array<bool, 3> periodic{Periodic, Periodic, false};
  using Neighbours = CellGrid;
  static constexpr bool contact_bookkeeping = false;  // reports from the grains and contacts
};

inline void validate(const Config& c) {
  require(c.grains >= 1 && c.grains <= 50000000, "--grains", double(c.grains), "1 <= grains <= 5e7");
  require(c.radius > 0 && std::isfinite(c.radius), "--radius", c.radius, "radius > 0 (m)");
  require(c.spread >= 0 && c.spread < 1, "--spread", c.spread, "0 <= spread < 1");
  require(c.density > 0 && std::isfinite(c.density), "--density", c.density, "density > 0 (kg/m^3)");
  require(c.width >= 0 && std::isfinite(c.width), "--width", c.width, "width >= 0 (m; 0: 25 mean diameters)");
  require(c.settle_ke > 0 && std::isfinite(c.settle_ke), "--settle-ke", c.settle_ke, "settle_ke > 0");
  require(c.max_time > 0 && std::isfinite(c.max_time), "--max-time", c.max_time, "max_time > 0 (s)");
  require(c.g > 0 && std::isfinite(c.g), "--gravity", c.g, "gravity > 0 (m/s^2)");
}

// Volume of the sphere (centre z, radius R) between the planes a < b.
inline double slab_volume(double z, double R, double a, double b) {
  const double lo = std::clamp(a - z, -R, R), hi = std::clamp(b - z, -R, R);
  auto F = [&](double s) { return R * R * s - s * s * s / 3.0; };
  return pi * (F(hi) - F(lo));
}

template <class Model, bool Periodic, class Hook, class Progress>
Result run(const Config& cfg, Hook&& hook, Progress&& progress) {
  validate(cfg);
  auto params = Model::Params::calibrate(cfg.spec);
  const double dt = cfg.dt == 0.0 ? cfg.spec.t_c / 50.0 : cfg.dt;
  check_time_step(dt, Model::critical_time_step(params, true));
  {  // the paper's 2a cap, from the load the radii and walls allow (src/integrator.hpp)
    const double r0 = cfg.radius * (1 - cfg.spread), r1 = cfg.radius * (1 + cfg.spread);
    cap_unloading_slope(params, dt, scene_load_bound(r0, r1, r0 * r0 * r0, r1 * r1 * r1, Periodic ? 1 : 3));
  }
  const double d = 2 * cfg.radius, W = cfg.width > 0 ? cfg.width : 25 * d;
  const double R_max = cfg.radius * (1 + cfg.spread), a = 1.2 * 2 * R_max;
  const int per_row = static_cast<int>(std::floor(W / a));
  require(per_row >= 3, "--width", W, "width >= 3.6 largest diameters (" + fmt(3 * a) + " m)");

  Simulator<Model, Scene<Periodic>> sim(params, dt);
  sim.box.lo = Vec3::Zero();
  sim.box.hi = Vec3(W, W, 1.0);  // z: not periodic, only sizes nothing
  sim.gravity = Vec3(0, 0, -cfg.g);
  sim.resort_every = 20;
  sim.skin = 0.1 * d;
  sim.walls.push_back(Wall{Vec3(0.5 * W, 0.5 * W, 0), Vec3::UnitZ(), 0.5 * W});
  if constexpr (!Periodic) {
    sim.walls.push_back(Wall{Vec3(0, 0.5 * W, 0.5 * W), Vec3::UnitX(), 0.5 * W});
    sim.walls.push_back(Wall{Vec3(0.5 * W, 0, 0.5 * W), Vec3::UnitY(), 0.5 * W});
    sim.walls.push_back(Wall{Vec3(W, 0.5 * W, 0.5 * W), -Vec3::UnitX(), 0.5 * W});
    sim.walls.push_back(Wall{Vec3(0.5 * W, W, 0.5 * W), -Vec3::UnitY(), 0.5 * W});
  }
  std::mt19937_64 rng(static_cast<std::uint64_t>(cfg.seed));
  std::uniform_real_distribution<double> sym(-1.0, 1.0);
  // Three draws in a fixed order: the order in which a constructor's arguments are evaluated is
  // the compiler's (GCC took them last to first, clang first to last, and so made another bed
  // from the same seed). z, y, x keeps the beds GCC made before.
  auto sym3 = [&] {
    const double z = sym(rng), y = sym(rng), x = sym(rng);
    return Vec3(x, y, z);
  };
  const double spacing = W / per_row;  // fills the period exactly
  std::vector<double> density(cfg.grains, cfg.density);
  for (long k = 0; k < cfg.grains; ++k) {
    const long ix = k % per_row, iy = k / per_row % per_row, iz = k / (long(per_row) * per_row);
    const double R = cfg.radius * (1 + cfg.spread * sym(rng));
    const Vec3 x((ix + 0.5) * spacing, (iy + 0.5) * spacing, R_max * 1.1 + iz * a);
    const Vec3 jitter = 0.05 * (a - 2 * R_max) * sym3();
    const double m = cfg.density * 4.0 / 3.0 * pi * R * R * R;
    sim.particles.add(x + jitter, R, m, 0.01 * sym3());
  }

  const double m_mean = cfg.density * pi / 6 * d * d * d;
  Result res;
  res.ke_scale = double(cfg.grains) * m_mean * cfg.g * d;
  const double top = sim.particles.x.back().z();
  const double fall = std::sqrt(2 * top / cfg.g);  // before this no criterion is looked at
  cli::keep(hook, "ke_history", res.ke_history);  // for restarts (run_control.hpp)
  cli::keep(hook, "stability", res.stability);
  hook(sim);
  for (;;) {
    sim.step();
    progress(sim.steps, sim.time, cfg.max_time);
    const bool look = sim.steps % 100 == 0;
    double ke = 0;
    if (look) {
      sim.require_finite();
      res.stability.add(sim.require_stable_scene(), dt);
      ke = sim.kinetic_energy();
      res.ke_history.emplace_back(sim.time, ke);
    }
    hook(sim);  // after the step's bookkeeping: a checkpoint holds all of it
    if (!look) continue;
    if (sim.time > fall && ke < cfg.settle_ke * res.ke_scale) {
      res.settled = true;
      res.settling_time = sim.time;
      break;
    }
    if (sim.time >= cfg.max_time) break;
  }
  sim.require_finite();
  res.end_time = sim.time;
  res.steps = sim.steps;
  res.builds = sim.neighbour_builds();
  res.kinetic_energy = sim.kinetic_energy();

  // The bed and what it is made of.
  const Particles& p = sim.particles;
  const std::size_t N = p.size();
  res.grains_kept = N;
  Box bed_box = sim.box;
  double z_max = 0, volume = 0;
  for (std::size_t k = 0; k < N; ++k) {
    z_max = std::max(z_max, p.x[k].z() + p.R[k]);
    volume += 4.0 / 3.0 * pi * std::pow(p.R[k], 3);
    bool out = p.x[k].z() < 0;
    for (int ax = 0; ax < 2; ++ax)
      if constexpr (!Periodic) out = out || p.x[k][ax] < 0 || p.x[k][ax] > W;
    res.outside_box += out;
  }
  bed_box.hi.z() = std::max(z_max * 1.05, 1e-3);
  res.bed = bed_of(sim, bed_box, density);
  if constexpr (Periodic) {  // positions back in the period, as the bed format expects
    for (auto& g : res.bed.grains)
      for (int ax = 0; ax < 2; ++ax) g.x[ax] -= W * std::floor(g.x[ax] / W);
  }
  // Surface: the height under which 99% of the grains' volume lies (bisection).
  double lo = 0, hi = z_max;
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (lo + hi);
    double below = 0;
    for (std::size_t k = 0; k < N; ++k) below += slab_volume(p.x[k].z(), p.R[k], -1.0, mid);
    (below < 0.99 * volume ? lo : hi) = mid;
  }
  res.surface = hi;
  res.bulk_from = 4 * d;
  res.bulk_to = res.surface - 4 * d;
  std::vector<int> count(N, 0);
  for (const auto& c : sim.pair_contacts()) {
    ++count[c.i];
    ++count[c.j];
    res.max_overlap_ratio = std::max(res.max_overlap_ratio, c.overlap / std::min(p.R[c.i], p.R[c.j]));
  }
  for (const auto& c : sim.wall_contacts()) {
    ++count[c.i];
    res.max_overlap_ratio = std::max(res.max_overlap_ratio, c.overlap / p.R[c.i]);
  }
  res.pair_contacts = sim.pair_contact_count();
  res.wall_contacts = sim.wall_contact_count();
  res.coordination = double(2 * res.pair_contacts + res.wall_contacts) / N;
  std::size_t none = 0, bulk = 0, bulk_contacts = 0;
  for (std::size_t k = 0; k < N; ++k) {
    none += count[k] == 0;
    if (p.x[k].z() > res.bulk_from && p.x[k].z() < res.bulk_to) { ++bulk; bulk_contacts += count[k]; }
  }
  res.no_contact_fraction = double(none) / N;
  res.coordination_bulk = bulk ? double(bulk_contacts) / bulk : 0.0;
  if (res.bulk_to > res.bulk_from) {
    double v = 0;
    for (std::size_t k = 0; k < N; ++k) v += slab_volume(p.x[k].z(), p.R[k], res.bulk_from, res.bulk_to);
    res.packing_fraction = v / (W * W * (res.bulk_to - res.bulk_from));
  }
  // Static estimate: the weight of the whole bed over the floor, shared by the grains of the
  // bottom layer, on a contact of the loading stiffness scale m (pi/t_c)^2 (every model's
  // loading slope is within 10% of it), per unit radius.
  const double n_bottom = double(per_row) * per_row;
  const double omega = pi / cfg.spec.t_c;
  res.static_overlap_ratio = (double(N) / n_bottom) * cfg.g / (omega * omega) / cfg.radius;
  return res;
}

}  // namespace dem::deposition
