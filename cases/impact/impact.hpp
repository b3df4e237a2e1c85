// Case "impact": a heavy sphere dropped on a settled bed, the scene that motivates the paper
// (a rock falling on a granular bed; Sec. I).
//
// The bed is read from a file (LAMMPS data format: the benchmark bed of ../shared/bench, or
// one `deposition` wrote), periodic sideways over a floor. It first relaxes alone for --relax
// seconds with the chosen model: the file holds no contact history, and each model rebuilds
// its own (a contact that already overlaps starts as if loaded along its virgin path). Then
// the projectile (--diameter, --projectile-density) appears above the middle of the bed, its
// lowest point a skin above the highest grain beneath it, moving down at the speed of a free
// fall from --drop-height, v0 = sqrt(2 g h). Contacts with it are calibrated like every other
// (per unit effective mass, so they last t_c too).
//
// Measured:
//   depth(t)        how far the projectile's lowest point is below where it started, i.e.
//                   below the bed surface under it (OUT/penetration.csv, with its speed)
//   final_depth     at the end of the run; total_drop = drop_height + final_depth, the
//                   distance the projectile fell in all (the abscissa of the crater-depth
//                   law of Uehara et al. 2003, depth ~ total_drop^(1/3))
//   stopping_time   from the impact until the projectile's speed falls below 1% of v0 for
//                   good (the run goes on --settle seconds past that, or to --max-time)
//   energies        the projectile's kinetic energy at impact plus the potential energy it and
//                   the bed lost, and where it went: dissipated by the contacts (each model's
//                   own ledger: work in minus work returned minus what is still stored), still
//                   stored in the contacts, and kinetic energy left. The simulator's energy
//                   ledger checks that nothing escapes: kinetic energy change = work of gravity
//                   - work done on the contacts, to round-off (energy_balance_error); the
//                   models' ledgers, summed over every contact (path_dissipated), differ from
//                   it by the integrator's energy error, O(dt^2).
#pragma once

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "../../models/common.hpp"
#include "../../src/bed.hpp"
#include "../../src/keep.hpp"
#include "../../src/simulator.hpp"

namespace dem::impact {

struct Config {
  std::string bed = "../shared/bench/bed_settled_20000.data";
  int replicate = 1;                 // n x n copies of the bed side by side
  double diameter = 5e-3;            // projectile (m)
  double projectile_density = 7800;  // kg/m^3 (steel)
  double drop_height = 0.05;         // m
  double aim_x = 0, aim_y = 0;       // m, the impact point from the middle of the box
  ContactSpec spec{0.9, 0.9, 1e-4, 0.5, 0.5};
  double dt = 0;                     // 0: t_c / 50
  double relax = 2e-3;               // s, the bed alone first
  double settle = 5e-3;              // s the projectile must stay slow before the run ends
  double max_time = 0.2;             // s after the impact
  double g = 9.81;
};

struct Sample {
  double time, depth, speed;
};

struct Result {
  std::size_t grains = 0;
  double v0 = 0, impact_energy = 0;
  double final_depth = 0, max_depth = 0, total_drop = 0;
  double stopping_time = -1;  // < 0: did not stop by max_time
  double end_time = 0;
  double dissipated = 0, stored = 0, kinetic_left = 0, potential_lost = 0;
  double path_dissipated = 0;  // the models' own ledgers, summed over every contact since the impact
  double energy_balance_error = 0;  // relative to the impact energy
  std::size_t max_projectile_contacts = 0;
  double max_overlap_ratio = 0;
  SceneStability stability;
  long steps = 0;
  std::vector<Sample> samples;
};

struct Scene : SceneTraits {
  static constexpr bool gravity = true;
  static constexpr bool walls = true;
  static constexpr bool energy_ledger = true;
  static constexpr std::array<bool, 3> periodic{true, true, false};
  using Neighbours = CellGrid;
  template <class Sim, class Out>
  static void particle_fields(const Sim& sim, std::size_t k, Out&& out) {
    std::size_t projectile = sim.particles.size() - 1;  // the last grain, or, in the relax, none:
    if constexpr (requires { sim.projectile_id; }) projectile = sim.projectile_id;
    out("projectile", sim.particles.id[k] == projectile ? 1.0 : 0.0, true);
  }
};

inline void validate(const Config& c) {
  require(c.replicate >= 1 && c.replicate <= 16, "--replicate", c.replicate, "1 <= replicate <= 16");
  require(c.diameter > 0 && std::isfinite(c.diameter), "--diameter", c.diameter, "diameter > 0 (m)");
  require(c.projectile_density > 0 && std::isfinite(c.projectile_density), "--projectile-density",
          c.projectile_density, "projectile_density > 0 (kg/m^3)");
  require(c.drop_height >= 0 && std::isfinite(c.drop_height), "--drop-height", c.drop_height, "drop_height >= 0 (m)");
  require(c.relax >= 0 && std::isfinite(c.relax), "--relax", c.relax, "relax >= 0 (s)");
  require(c.settle > 0 && std::isfinite(c.settle), "--settle", c.settle, "settle > 0 (s)");
  require(c.max_time > 0 && std::isfinite(c.max_time), "--max-time", c.max_time, "max_time > 0 (s)");
  require(c.g > 0 && std::isfinite(c.g), "--gravity", c.g, "gravity > 0 (m/s^2)");
}

// The simulator of this scene, which knows the projectile's id (the bed's size) so that the
// frames of the relax, before it exists, mark no grain as the projectile.
template <class Model>
struct ImpactSimulator : Simulator<Model, Scene> {
  using Simulator<Model, Scene>::Simulator;
  std::size_t projectile_id = 0;
};

// What the run has measured so far, plain data: a checkpoint carries it (cli::keep).
struct Running {
  bool impacted = false;  // the relax is over and the projectile is in
  double t0 = 0, ke0 = 0, pe0 = 0, stored0 = 0, z_start = 0, slow_since = -1;
  double path_dissipated = 0, max_depth = 0;
  double max_overlap = 0;  // the deepest pair overlap over the smaller radius, every 10 steps
  std::size_t max_projectile_contacts = 0;
  SceneStability stability;  // the scene's time-step bound, looked at every 64 / 500 steps
};

template <class Model, class Hook, class Progress>
Result run(const Config& cfg, Hook&& hook, Progress&& progress) {
  validate(cfg);
  const Bed bed = replicate(read_bed(cfg.bed), cfg.replicate, cfg.replicate);
  require(!bed.grains.empty(), "--bed", 0.0, "a bed with at least one grain");
  auto params = Model::Params::calibrate(cfg.spec);
  const double dt = cfg.dt == 0.0 ? cfg.spec.t_c / 50.0 : cfg.dt;
  check_time_step(dt, Model::critical_time_step(params, true));
  cap_unloading_slope(params, dt, bed_load_bound(bed, 1));  // the projectile is heavier: a small share

  ImpactSimulator<Model> sim(params, dt);
  sim.box = bed.box;
  sim.gravity = Vec3(0, 0, -cfg.g);
  double d_mean = 0;
  for (const auto& g : bed.grains) d_mean += g.diameter;
  d_mean /= bed.grains.size();
  sim.skin = 0.1 * d_mean;
  sim.resort_every = 20;
  sim.walls.push_back(Wall{0.5 * (bed.box.lo + bed.box.hi).cwiseProduct(Vec3(1, 1, 0)), Vec3::UnitZ(),
                          0.5 * bed.box.length().x()});  // the floor; its point only places the drawn patch
  add_bed(sim.particles, bed);
  Result res;
  res.grains = bed.grains.size();
  auto potential = [&] {  // of every grain and the projectile, relative to the floor
    double e = 0;
    for (std::size_t k = 0; k < sim.particles.size(); ++k) e += sim.particles.m[k] * cfg.g * sim.particles.x[k].z();
    return e;
  };
  const double Dp = cfg.diameter, Rp = 0.5 * Dp;
  const Vec3 L = bed.box.length();
  const Vec3 c = 0.5 * (bed.box.lo + bed.box.hi) + Vec3(cfg.aim_x, cfg.aim_y, 0);
  require(Dp + 2 * d_mean < 0.5 * std::min(L.x(), L.y()), "--diameter", Dp,
          "diameter < half the bed's width minus two grains (" + fmt(0.5 * std::min(L.x(), L.y()) - 2 * d_mean) + " m)");
  // The bed is periodic sideways, so any point is a spot of the same bed: another aim samples
  // how much a depth owes to the grains under the projectile. Within half a side either way,
  // so that one aim names one spot.
  require(std::isfinite(cfg.aim_x) && std::abs(cfg.aim_x) <= 0.5 * L.x(), "--aim-x", cfg.aim_x,
          "|aim_x| <= half the bed's side (" + fmt(0.5 * L.x()) + " m)");
  require(std::isfinite(cfg.aim_y) && std::abs(cfg.aim_y) <= 0.5 * L.y(), "--aim-y", cfg.aim_y,
          "|aim_y| <= half the bed's side (" + fmt(0.5 * L.y()) + " m)");
  res.v0 = std::sqrt(2 * cfg.g * cfg.drop_height);
  const double mp = cfg.projectile_density * pi / 6 * Dp * Dp * Dp;
  res.impact_energy = 0.5 * mp * res.v0 * res.v0;
  // The projectile is the last grain (its id is the bed's size, whatever the memory order).
  const std::uint32_t projectile = static_cast<std::uint32_t>(bed.grains.size());
  sim.projectile_id = projectile;
  using RunModel = typename Simulator<Model, Scene>::model_type;
  auto path = [&](const auto& c) {  // dissipated on the model's own force-overlap paths
    if constexpr (keeps_books<RunModel>())
      return c.normal.ledger.dissipated() + c.tangential.state.ledger.dissipated();
    else
      return 0.0;
  };
  Running st;
  cli::keep(hook, "running", st);
  cli::keep(hook, "samples", res.samples);
  cli::adds_grains(hook, bed.grains.size() + 1, res.v0);

  // The projectile, above the middle, a skin above the highest grain under it.
  auto drop_the_projectile = [&] {
    sim.require_finite();
    double top = 0;
    for (std::size_t k = 0; k < sim.particles.size(); ++k) {
      const Vec3& x = sim.particles.x[k];
      Vec3 d = x - c;
      for (int a = 0; a < 2; ++a) d[a] -= L[a] * std::round(d[a] / L[a]);
      if (std::hypot(d.x(), d.y()) < Rp + sim.particles.R[k]) top = std::max(top, x.z() + sim.particles.R[k]);
    }
    const double z0 = top + sim.skin + Rp;
    sim.particles.add(Vec3(c.x(), c.y(), z0), Rp, mp, Vec3(0, 0, -res.v0));
    sim.restart();
    // From here on the simulator's ledger balances exactly: KE - KE0 = W_gravity - W_contacts.
    sim.reset_energy_ledger();
    st.impacted = true;
    st.t0 = sim.time;
    st.ke0 = sim.kinetic_energy();
    st.pe0 = potential();
    st.z_start = z0 - Rp;  // lowest point at the start
    st.slow_since = -1;
    // What the bed's contacts hold at the impact: the work done on them from here on is what
    // they dissipate plus the change of what they hold (not all of what they hold at the end).
    if constexpr (keeps_books<RunModel>()) {
      for (const auto& cc : sim.pair_contacts()) st.stored0 += cc.normal.ledger.stored + cc.tangential.state.ledger.stored;
      for (const auto& cc : sim.wall_contacts()) st.stored0 += cc.normal.ledger.stored + cc.tangential.state.ledger.stored;
    }
    // Contacts open at the impact count from there: subtract what they had dissipated before.
    for (const auto& cc : sim.pair_contacts()) st.path_dissipated -= path(cc);
    for (const auto& cc : sim.wall_contacts()) st.path_dissipated -= path(cc);
  };
  // The bed alone first, with this model's own contact histories. The hook runs from the
  // first step on (frames, limits, signals, checkpoints, the failure diagnosis: a non-finite
  // state or grains through each other stop the run with a last frame and its state). The
  // projectile is dropped just before the first step after the relax, so that no checkpoint
  // falls between its arrival and the step that takes it into the neighbour lists: the frames
  // of the relax show the bed alone, the projectile appears in the next one.
  auto relaxing = [&] { return sim.time < cfg.relax - 0.5 * dt; };
  hook(sim);  // on --restart: the saved state, in the relax or after the impact
  if (sim.particles.size() != bed.grains.size() + (st.impacted ? 1 : 0))
    throw std::runtime_error("the restart file's grains do not match its phase of the run (" + std::to_string(sim.particles.size()) +
                             " grains, " + (st.impacted ? "after" : "before") + " the impact): allowed a file of this scene");
  while (!st.impacted) {
    if (!relaxing()) { drop_the_projectile(); break; }
    sim.step();
    progress(sim.steps, sim.time);
    if ((sim.steps & 63) == 0) {
      sim.require_finite();
      st.stability.add(sim.require_stable_scene(), dt);
    }
    hook(sim);
  }

  Simulator<Model, Scene>& run = sim;
  const double t0 = st.t0;
  for (;;) {
    run.step();
    for (const auto& cc : run.closed_pairs()) st.path_dissipated += path(cc);
    for (const auto& cc : run.closed_wall_contacts()) st.path_dissipated += path(cc);
    progress(run.steps, run.time - t0, cfg.max_time);
    const std::size_t k = run.index_of(projectile);
    const Vec3& v = run.particles.v[k];
    const double depth = st.z_start - (run.particles.x[k].z() - Rp);
    st.max_depth = std::max(st.max_depth, depth);
    if (run.steps % 10 == 0) {
      res.samples.push_back({run.time - t0, depth, v.norm()});
      // How soft the contacts are under the impact (the deepest moment, not the bed at rest).
      st.max_overlap = std::max(st.max_overlap, run.largest_overlap_ratio());
    }
    const bool slow = v.norm() < 0.01 * std::max(res.v0, 1e-3);
    if (slow && st.slow_since < 0) st.slow_since = run.time - t0;
    if (!slow) st.slow_since = -1;
    if (run.steps % 500 == 0) {
      run.require_finite();
      st.stability.add(run.require_stable_scene(), dt);
      std::size_t n = 0;
      for (const auto& cc : run.pair_contacts())
        if (cc.i == k || cc.j == k) ++n;
      st.max_projectile_contacts = std::max(st.max_projectile_contacts, n);
    }
    hook(sim);  // after the step's bookkeeping: a checkpoint holds all of it
    if (st.slow_since >= 0 && run.time - t0 - st.slow_since >= cfg.settle) break;
    if (run.time - t0 >= cfg.max_time) break;
  }
  res.max_depth = st.max_depth;
  res.max_projectile_contacts = st.max_projectile_contacts;
  res.max_overlap_ratio = std::max(st.max_overlap, run.largest_overlap_ratio());
  res.stability = st.stability;
  res.path_dissipated = st.path_dissipated;
  const double z_start = st.z_start, ke0 = st.ke0, pe0 = st.pe0, stored0 = st.stored0;
  run.require_finite();
  const std::size_t k = run.index_of(projectile);
  res.final_depth = z_start - (run.particles.x[k].z() - Rp);
  res.total_drop = cfg.drop_height + res.final_depth;
  res.stopping_time = st.slow_since >= 0 ? st.slow_since : -1;
  res.end_time = run.time - t0;
  res.steps = run.steps;
  res.potential_lost = pe0 - potential();
  res.kinetic_left = run.kinetic_energy();
  // The models' own ledgers: dissipated = in - returned - stored over closed and open contacts.
  double work = run.contact_work();
  double stored = 0;
  if constexpr (keeps_books<typename Simulator<Model, Scene>::model_type>()) {
    for (const auto& cc : run.pair_contacts()) stored += cc.normal.ledger.stored + cc.tangential.state.ledger.stored;
    for (const auto& cc : run.wall_contacts()) stored += cc.normal.ledger.stored + cc.tangential.state.ledger.stored;
  }
  res.stored = stored;
  for (const auto& cc : run.pair_contacts()) res.path_dissipated += path(cc);
  for (const auto& cc : run.wall_contacts()) res.path_dissipated += path(cc);
  // The integrator's exact account: work done on the contacts = KE lost + gravity's work; what
  // the contacts took and do not hold any more is dissipated.
  res.dissipated = work - (stored - stored0);
  const double gravity_work = run.gravity_work();
  res.energy_balance_error = (run.kinetic_energy() - ke0 - gravity_work + work) / res.impact_energy;
  return res;
}

}  // namespace dem::impact
