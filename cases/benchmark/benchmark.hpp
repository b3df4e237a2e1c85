// Case "benchmark": the settled bed of ../shared/bench (20,000 grains of 1 mm on a floor,
// periodic in x and y), run for a fixed number of steps to measure the cost of a step. Every
// parameter is the bed's README's, so that LAMMPS and LIGGGHTS run the same scene
// (cases/benchmark/run generates their decks and runs all three side by side):
//
//   linear spring-dashpot: k_n = 646.690645671 N/m, gamma_n = 2107.21031316 1/s (per unit
//   m_eff), k_t = 2/7 k_n, gamma_t = gamma_n / 2, Coulomb mu = 0.5; the floor (z = 0) with the
//   same numbers and m_eff = m; gravity 9.81 m/s^2; dt = 2e-6 s; skin 1e-4 m.
//
// Our viscoelastic model stores stiffness and damping per unit effective mass (one parameter
// set for every pair), and its tangential coefficients per unit tangential mass m_t (Eq. 20):
// for equal solid spheres m_t = (2/7) m_eff, so k_t = 2/7 k_n is kt = kn per unit m_t, and
// gamma_t m_eff = ct m_t gives ct = 7/2 gamma_t. A wall contact has m_eff = m and m_t = 2/7 m,
// twice the pair's: its per-mass stiffnesses are halved to keep the same k in N/m, its
// dampings kept. The Walton and paper's models, which have no peer, are calibrated from
// e_n = 0.9, e_t = 0.9, t_c = 1e-4 s, alpha = 0.5, mu = 0.5, the floor as every pair.
//
// Larger beds: --replicate n puts n x n copies side by side (80,000 and 320,000 grains).
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <string>
#include <type_traits>

#include "../../models/viscoelastic.hpp"
#include "../../src/bed.hpp"
#include "../../src/simulator.hpp"

namespace dem::benchmark {

struct Config {
  std::string bed = "../shared/bench/bed_settled_20000.data";
  int replicate = 1;
  long steps = 5000, warmup = 1000;
  double dt = 2e-6, skin = 1e-4;
  long resort_every = 20;  // neighbour builds between re-sorts of the grains in memory
  ContactSpec spec{0.9, 0.9, 1e-4, 0.5, 0.5};
};

struct Scene : SceneTraits {
  static constexpr bool gravity = true;
  static constexpr bool walls = true;
  static constexpr std::array<bool, 3> periodic{true, true, false};
  using Neighbours = CellGrid;
  static constexpr bool contact_bookkeeping = false;  // like the peers: no per-contact ledger
  static constexpr bool contact_forces = false;       // nor per-contact forces kept for output
};

// The bed's numbers, for our viscoelastic model (see above); the other models are calibrated.
template <class Model>
std::pair<typename Model::Params, typename Model::Params> parameters(const Config& cfg, double grain_mass) {
  if constexpr (std::is_same_v<Model, Viscoelastic> || std::is_same_v<Model, ViscoelasticT<false>>) {
    const double kn = 646.690645671, gamma_n = 2107.21031316, kt = 2.0 / 7.0 * kn, gamma_t = 0.5 * gamma_n;
    const double m_eff = 0.5 * grain_mass, m_t = 2.0 / 7.0 * m_eff;
    typename Model::Params p;
    p.kn = kn / m_eff;
    p.cn = gamma_n;
    p.kt = kt / m_t;
    p.ct = gamma_t * m_eff / m_t;
    p.mu = cfg.spec.mu;
    typename Model::Params w = p;
    w.kn = p.kn / 2;
    w.kt = p.kt / 2;
    return {p, w};
  } else {
    const auto p = Model::Params::calibrate(cfg.spec);
    return {p, p};
  }
}

struct Result {
  std::size_t grains = 0;
  long steps = 0;
  double seconds = 0;  // the timed loop
  double cpu_seconds = 0;  // CPU time of the process in the timed loop (all threads)
  double particle_steps_per_second = 0;
  double contacts_per_grain = 0;  // (2 grain-grain + grain-wall contacts) / N, at the end
  double slots_per_grain = 0;     // candidate pairs of the neighbour list per grain
  double near_slots_per_grain = 0;  // of which in the near list (what the pair loop visits), at the end
  long builds = 0;                // neighbour builds in the timed loop
  long near_builds = 0;           // near lists made in the timed loop
  double bytes_per_grain = 0, bytes_per_slot = 0;
  double kinetic_energy_start = 0, kinetic_energy_end = 0;
  double max_overlap = 0;         // over the contacts at the end, in m
  SceneStability stability;       // the scene's time-step bound, after the warm-up and at the end
};

template <class Model, class Sim>
double bytes_per_grain(const Sim& sim) {
  const Particles& p = sim.particles;
  const std::size_t vecs = p.x.size() + p.v.size() + p.w.size() + p.f.size() + p.t.size() + p.v_mean.size() +
                           p.w_mean.size() + p.v_rate.size() + p.w_rate.size() + p.x_build.size();
  const std::size_t bytes = vecs * sizeof(Vec3) + (p.R.size() + p.m.size() + p.I.size() + p.inv_m.size() + p.inv_I.size()) * sizeof(double) +
                            2 * p.id.size() * sizeof(std::uint32_t);  // ids, near-list row starts
  return double(bytes) / p.size();
}

// Integrator: VelocityVerlet, or EventVerlet (cases/accuracy/cost.cpp measures what it costs).
// Hook (optional): the run control (src/run_control.hpp), called before the warm-up and after
// each of its steps; in the timed loop only its limits, between chunks of steps.
template <class Model, class Integrator = VelocityVerlet, class Progress, class Hook = NoHook>
Result run(const Config& cfg, Progress&& progress, Hook&& hook = {}) {
  require(cfg.replicate >= 1 && cfg.replicate <= 64, "--replicate", cfg.replicate, "1 <= replicate <= 64");
  require(cfg.steps >= 1, "--steps", double(cfg.steps), "steps >= 1");
  require(cfg.warmup >= 0, "--warmup", double(cfg.warmup), "warmup >= 0");
  require(cfg.resort_every >= 0, "--resort-every", double(cfg.resort_every), "resort_every >= 0 (0: never)");
  require(std::isfinite(cfg.skin) && cfg.skin > 0, "--skin", cfg.skin, "skin > 0 (m)");
  const Bed bed = replicate(read_bed(cfg.bed), cfg.replicate, cfg.replicate);
  require(!bed.grains.empty(), "--bed", 0.0, "a bed with at least one grain");
  const auto [params, wall_params] = parameters<Model>(cfg, bed.grains[0].mass());
  check_time_step(cfg.dt, Model::critical_time_step(params, true));

  Simulator<Model, Scene, Integrator> sim(params, cfg.dt);
  sim.wall_params = wall_params;
  cap_unloading_slope(sim.params, cfg.dt, bed_load_bound(bed, 1));
  cap_unloading_slope(sim.wall_params, cfg.dt, bed_load_bound(bed, 1));
  sim.box = bed.box;
  sim.skin = cfg.skin;
  sim.resort_every = cfg.resort_every;
  sim.gravity = Vec3(0, 0, -9.81);
  sim.walls.push_back(Wall{0.5 * (bed.box.lo + bed.box.hi).cwiseProduct(Vec3(1, 1, 0)), Vec3::UnitZ(),
                          0.5 * bed.box.length().x()});  // the floor; its point only places the drawn patch
  add_bed(sim.particles, bed);

  Result r;
  r.grains = sim.particles.size();
  hook(sim);
  for (long s = 0; s < cfg.warmup; ++s) { sim.step(); progress(sim.steps, sim.time); hook(sim); }
  sim.require_finite();
  if (sim.steps > 0) r.stability.add(sim.require_stable_scene(), cfg.dt);
  r.kinetic_energy_start = sim.kinetic_energy();
  const long builds0 = sim.neighbour_builds(), near_builds0 = sim.near_builds();
  const auto t0 = std::chrono::steady_clock::now();
  const std::clock_t c0 = std::clock();
  // In chunks that end at multiples of 64 steps and at the hook's --max-steps, where the hook
  // looks at its limits (signals, steps, wall time): inside a chunk, nothing but the steps.
  for (long done = 0; done < cfg.steps;) {
    long chunk = std::min(cfg.steps - done, 64 - (sim.steps & 63));
    if constexpr (requires { hook.max_steps(); }) chunk = std::clamp(hook.max_steps() - sim.steps, 1L, chunk);
    for (long s = 0; s < chunk; ++s) { sim.step(); progress(sim.steps, sim.time); }
    done += chunk;
    if constexpr (requires { hook.limits(sim); }) hook.limits(sim);
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.cpu_seconds = double(std::clock() - c0) / CLOCKS_PER_SEC;
  sim.require_finite();
  r.stability.add(sim.require_stable_scene(), cfg.dt);
  hook(sim);
  r.steps = cfg.steps;
  r.builds = sim.neighbour_builds() - builds0;
  r.near_builds = sim.near_builds() - near_builds0;
  r.particle_steps_per_second = double(r.grains) * r.steps / r.seconds;
  r.contacts_per_grain = double(2 * sim.pair_contact_count() + sim.wall_contact_count()) / r.grains;
  r.slots_per_grain = double(sim.pair_slots()) / r.grains;
  r.near_slots_per_grain = double(sim.near_slots()) / r.grains;
  r.bytes_per_grain = bytes_per_grain<Model>(sim);
  r.bytes_per_slot = double(sim.bytes_per_slot());
  r.kinetic_energy_end = sim.kinetic_energy();
  for (const auto& c : sim.pair_contact_states()) r.max_overlap = std::max(r.max_overlap, c.overlap);
  return r;
}

}  // namespace dem::benchmark
