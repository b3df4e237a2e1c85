// Case "column": the bead column of Sec. IV.A (Fig. 3), the paper's multiparticle experiment.
//
// n identical beads stacked above a fixed plate, no gravity, all falling at v_i < 0, with a gap
// l_i between neighbours and between the lowest bead and the plate. Contacts are numbered from
// the plate: contact 1 is plate/bead 1, contact k is bead k-1/bead k. The beads move along the
// vertical only, so the scene compiles out rotation, tangential forces and the neighbour
// search (bead k can only touch bead k-1).
//
// The run stops when no contact can occur any more: no contact force acts and every gap
// opens (each bead faster upwards than the one below it, the lowest one moving up). Then
//   epsilon = final kinetic energy / initial kinetic energy.
//
// Energy per contact, as the paper counts it (Sec. VI):
//   work_in        work of the contact force in all loading and reloading phases
//   work_returned  work given back in the unloading phases
//   dissipated     work_in - work_returned (the area enclosed by the force-overlap path)
//   net_at_last_unloading  work_in - work_returned when the last unloading began: the other
//                  reading of "energy brought" (Fig. 7; README)
// These follow each model's own force-overlap path exactly. Separately, the simulator's energy
// ledger books the work the integrator actually transferred: energy_balance_error
// = (KE_i - KE_f - sum of that work)/KE_i checks that no force escapes the accounting, and
// path_balance_error = (KE_i - KE_f - sum of path dissipation)/KE_i is velocity Verlet's
// energy error, O(dt^2).
#pragma once

#include <cmath>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "../../models/common.hpp"
#include "../../src/integrator.hpp"
#include "../../src/keep.hpp"
#include "../../src/simulator.hpp"

namespace dem::column {

struct Config {
  int beads = 10;
  double mass = 0.188;    // kg
  double radius = 0.018;  // m
  double v0 = -0.2;       // m/s, < 0
  double gap = 0.0;       // l_i, m
  ContactSpec spec{0.9, 0.9, 1e-4, 0.5, 0.5};
  double dt = 0.0;        // 0: t_c / 200
  std::vector<int> record;  // contacts whose force-overlap path is kept
  bool allow_large_dt = false;  // run beyond the time-step limit, with a warning
};

struct ContactSummary {
  int index = 0;
  double work_in = 0, work_returned = 0, dissipated = 0, net_at_last_unloading = 0;
  double dissipated_discrete = 0;  // the integrator's account
  int reversals = 0, episodes = 0, clamped_chord = 0, clamped_drop = 0, capped = 0;
};

struct PathPoint {
  int contact;
  double time, overlap, force;
};

struct Result {
  double epsilon = 0, ke_initial = 0, ke_final = 0;
  double energy_balance_error = 0, path_balance_error = 0;
  double end_time = 0;
  long steps = 0;
  double dt = 0;
  std::vector<ContactSummary> contacts;  // index 1 (plate) .. n (top)
  // The paper's model recomputes k(2a) at each unloading (Eq. 26-27); near a knee at xi it is
  // steep without bound. Over every sample on a 2a branch: the largest k(2a)/k(1), and the
  // smallest margin 2/(omega_2a dt) (omega_2a^2 = k(2a)/m_eff; below 1 that branch alone is
  // beyond velocity Verlet's limit), with the number of such samples. 0 for the other laws.
  double largest_k2a_ratio = 0, smallest_k2a_margin = 0;
  long samples_beyond_k2a_limit = 0;
  std::vector<PathPoint> paths;
};

struct Scene : SceneTraits {
  static constexpr bool rotation = false;
  static constexpr bool tangential = false;
  static constexpr bool walls = true;
  static constexpr bool energy_ledger = true;
  using Neighbours = Chain;
  // In ParaView: beads numbered 1 (bottom) .. n, contacts by the paper's index (Fig. 3).
  template <class Sim, class Out>
  static void particle_fields(const Sim&, std::size_t k, Out&& out) { out("bead", double(k + 1), true); }
  template <class Sim, class Record, class Out>
  static void contact_fields(const Sim&, const Record& c, bool wall, Out&& out) {
    out("contact_index", wall ? 1.0 : double(c.j + 1), true);
  }
};

template <class Model, class Integrator = VelocityVerlet>
using ColumnSimulator = Simulator<Model, Scene, Integrator>;

inline void validate(const Config& c) {
  require(c.beads >= 1 && c.beads <= 100000, "--beads", c.beads, "1 <= beads <= 100000");
  require(c.mass > 0 && std::isfinite(c.mass), "--mass", c.mass, "mass > 0 (kg)");
  require(c.radius > 0 && std::isfinite(c.radius), "--radius", c.radius, "radius > 0 (m)");
  require(c.v0 < 0 && std::isfinite(c.v0), "--v0", c.v0, "v0 < 0 (m/s, falling)");
  require(c.gap >= 0 && std::isfinite(c.gap), "--gap", c.gap, "gap >= 0 (m)");
  for (int k : c.record)
    require(k >= 1 && k <= c.beads, "--record", k, "contact indices 1 .. beads");
}

// k(1) per unit effective mass of the paper's model (0 for the others).
template <class P>
double loading_slope(const P& p) {
  if constexpr (requires { p.k1n; }) return p.k1n; else return 0.0;
}

// The largest number of simultaneous contacts of a bead (the scene's time-step bound).
inline int contacts_per_grain(const Config& c) { return c.beads > 1 ? 2 : 1; }

// Set up the stack; `hook(sim)` is called after every step (output, observers).
// Integrator: VelocityVerlet (default) or EventVerlet (src/integrator.hpp).
template <class Model, class Integrator = VelocityVerlet, class Hook = NoHook>
Result run(const Config& cfg, Hook&& hook = {}) {
  validate(cfg);
  typename Model::Params params = Model::Params::calibrate(cfg.spec, false);
  const double dt = cfg.dt == 0.0 ? cfg.spec.t_c / 200.0 : cfg.dt;
  // A bead touches the one below and the one above (the lowest, the plate): up to 2 contacts,
  // so the chain's modes reach sqrt(2) times a single contact's frequency (src/integrator.hpp).
  check_time_step(dt, Model::critical_time_step(params, false, contacts_per_grain(cfg)), cfg.allow_large_dt, contacts_per_grain(cfg));
  cap_unloading_slope(params, dt, contacts_per_grain(cfg));
  // Round-off: the overlaps, ~|v0| t_c/pi, against 2^16 ulps of the top bead's height.
  {
    const double X = cfg.beads * (2 * cfg.radius + cfg.gap) + cfg.gap, need = resolved_overlap(X), tau = cfg.spec.t_c / pi;
    if (!(-cfg.v0 * tau >= need)) {
      const std::string why = " (overlaps ~|v0| t_c/pi = " + fmt(-cfg.v0 * tau) + " m must span 2^16 ulps of the coordinates, ~" + fmt(X) +
                              " m: " + fmt(need) + " m; below that rounding sets the restitution)";
      if (!(0.1 * tau >= need))
        require(false, "--t-c", cfg.spec.t_c, "t_c >= " + fmt(pi * need / -cfg.v0) + " s at --v0 " + fmt(cfg.v0) + why);
      require(false, "--v0", cfg.v0, "v0 <= " + fmt(-need / tau) + " m/s at --t-c " + fmt(cfg.spec.t_c) + why);
    }
  }

  ColumnSimulator<Model, Integrator> sim(params, dt);
  const double R = cfg.radius, l = cfg.gap;
  sim.walls.push_back(Wall{Vec3::Zero(), Vec3::UnitZ(), 4 * R});
  for (int k = 0; k < cfg.beads; ++k)
    sim.particles.add(Vec3(0, 0, R + l + k * (2 * R + l)), R, cfg.mass, Vec3(0, 0, cfg.v0));

  const int n = cfg.beads;
  Result res;
  res.dt = dt;
  res.contacts.resize(n);
  for (int k = 0; k < n; ++k) res.contacts[k].index = k + 1;
  // Per contact: last overlap and ledger, to catch the start of each unloading.
  struct Track { double overlap = 0, net = 0, net_last = 0; bool unloading = false; };
  std::vector<Track> track(n);
  std::vector<char> recorded(n + 1, 0);
  for (int k : cfg.record) recorded[k] = 1;

  auto index_of = [](const auto& c, bool wall) { return wall ? 1 : int(c.j) + 1; };
  auto book_closed = [&](const auto& c, bool wall) {
    const int k = index_of(c, wall);
    ContactSummary& s = res.contacts[k - 1];
    const Ledger& L = c.normal.ledger;
    s.work_in += L.work_in;
    s.work_returned += L.work_returned;
    s.dissipated += L.work_in - L.work_returned;
    s.net_at_last_unloading += track[k - 1].unloading ? track[k - 1].net_last : L.work_in - L.work_returned;
    s.dissipated_discrete += c.work;
    s.reversals += c.normal.reversals;
    s.episodes += 1;
    if constexpr (requires { c.normal.clamped_chord; }) {
      s.clamped_chord += c.normal.clamped_chord;
      s.clamped_drop += c.normal.clamped_drop;
      s.capped += c.normal.capped;
    }
    track[k - 1] = Track{};
  };
  auto observe = [&](const auto& c, bool wall) {
    const int k = index_of(c, wall);
    Track& t = track[k - 1];
    const double net = c.normal.ledger.work_in - c.normal.ledger.work_returned;
    if (c.overlap < t.overlap && !t.unloading) { t.unloading = true; t.net_last = t.net; }
    else if (c.overlap > t.overlap) t.unloading = false;
    t.overlap = c.overlap;
    t.net = net;
    if (recorded[k]) res.paths.push_back({k, sim.time, c.overlap, c.normal_force});
    if constexpr (requires { c.normal.k2a; }) {
      if (c.normal.branch == Branch::unloading && c.normal.k2a > 0) {
        const double ratio = c.normal.k2a / (loading_slope(params) * c.m_eff), margin = 2.0 / (std::sqrt(c.normal.k2a / c.m_eff) * dt);
        res.largest_k2a_ratio = std::max(res.largest_k2a_ratio, ratio);
        res.smallest_k2a_margin = res.smallest_k2a_margin == 0 ? margin : std::min(res.smallest_k2a_margin, margin);
        res.samples_beyond_k2a_limit += margin < 1;
      }
    }
  };

  res.ke_initial = sim.kinetic_energy();
  // What a restart must carry besides the simulator (the hook saves it; see run_control.hpp).
  cli::keep(hook, "contacts", res.contacts);
  cli::keep(hook, "paths", res.paths);
  cli::keep(hook, "track", track);
  cli::keep(hook, "largest_k2a_ratio", res.largest_k2a_ratio);
  cli::keep(hook, "smallest_k2a_margin", res.smallest_k2a_margin);
  cli::keep(hook, "samples_beyond_k2a_limit", res.samples_beyond_k2a_limit);
  hook(sim);
  const double t_max = 2000.0 * cfg.spec.t_c + 50.0 * n * (l + 2 * R) / -cfg.v0;
  for (;;) {
    sim.step();
    for (const auto& c : sim.closed_wall_contacts()) book_closed(c, true);
    for (const auto& c : sim.closed_pairs()) book_closed(c, false);
    bool forces = false;
    for (const auto& c : sim.wall_contacts()) { observe(c, true); forces |= c.normal_force != 0.0; }
    for (const auto& c : sim.pair_contacts()) { observe(c, false); forces |= c.normal_force != 0.0; }
    hook(sim);
    if (sim.steps % 1024 == 0) sim.require_finite();
    if (!forces) {
      bool opening = sim.particles.v[0].z() > 0;
      for (int k = 1; k < n && opening; ++k)
        opening = sim.particles.v[k].z() > sim.particles.v[k - 1].z();
      if (opening) break;
    }
    if (sim.time > t_max)
      throw std::runtime_error("the column did not come apart within " + fmt(t_max) + " s");
  }
  // Contacts still overlapping without force (Walton's plastic overlap): their path is over.
  for (const auto& c : sim.wall_contacts()) book_closed(c, true);
  for (const auto& c : sim.pair_contacts()) book_closed(c, false);

  sim.require_finite();
  res.ke_final = sim.kinetic_energy();
  res.epsilon = res.ke_final / res.ke_initial;
  double path = 0;
  for (const auto& s : res.contacts) path += s.dissipated;
  res.energy_balance_error = (res.ke_initial - res.ke_final - sim.contact_work()) / res.ke_initial;
  res.path_balance_error = (res.ke_initial - res.ke_final - path) / res.ke_initial;
  res.end_time = sim.time;
  res.steps = sim.steps;
  return res;
}

}  // namespace dem::column
