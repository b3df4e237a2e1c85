// Stability on stiff and extreme cases (issue 8): each model's critical step and the scene bound
// (src/integrator.hpp) against the measured onset of energy growth, and the round-off refusals.
#define BOOST_TEST_MODULE stability
#include <boost/test/unit_test.hpp>

#include <iostream>
#include <memory>

#include "cases/collision/collision.hpp"
#include "cases/column/column.hpp"
#include "models/pournin.hpp"
#include "models/pournin_gross.hpp"
#include "models/viscoelastic.hpp"
#include "models/walton.hpp"

using namespace dem;

namespace {

// A bead resting on a plane under gravity, released at rest from 1.5 times its equilibrium
// overlap: a contact that never opens, so the step's linear stability, not the switching on
// and off, decides. Viscoelastic: the damped oscillator about mg/k. Walton: it unloads along
// its elastic line (k2 = k1/e^2, the stiffest branch) and oscillates on it between 0.5 and
// 1.5 mg. The paper's model: down along 2a (the single-contact slope that critical_time_step
// uses), up along k1, a new 2a at each reversal.
struct Bead : SceneTraits {
  static constexpr bool rotation = false;
  static constexpr bool tangential = false;
  static constexpr bool gravity = true;
  static constexpr bool walls = true;
  using Neighbours = NoPairs;
};

// What a step does to the bead, over `steps` steps: the largest |force - mg| in units of its
// initial 0.5 mg (a stable step keeps Walton's bead on its elastic line: at most 1), and the
// largest kinetic energy over the last quarter over that of the first quarter (a stable step
// lets the dashpot damp the oscillation out: 1e-18 after 4000 steps at e = 0.9; geometric
// growth, or no decay at all, beyond the limit, where a period-2 mode takes over).
struct Growth {
  double force = 0, energy = 0;
};
template <class Model>
Growth bead_growth(const ContactSpec& spec, double dt, long steps) {
  const auto p = Model::Params::calibrate(spec, false);
  Simulator<Model, Bead> sim(p, dt);
  const double m = 0.01, R = 0.005, g = 9.81;
  sim.gravity = Vec3(0, 0, -g);
  sim.walls.push_back(Wall{Vec3::Zero(), Vec3::UnitZ(), 3 * R});
  // the first slope the bead sees: k (viscoelastic) or k(1) (loading, Walton and the paper's)
  double k1 = 0;
  if constexpr (requires { p.kn; }) k1 = p.kn * m; else k1 = p.k1n * m;
  sim.particles.add(Vec3(0, 0, R - 1.5 * m * g / k1), R, m);
  double early = 0, late = 0;
  Growth r;
  for (long k = 0; k < steps; ++k) {
    sim.step();
    const double ke = sim.kinetic_energy();
    if (!std::isfinite(ke)) return {1e300, 1e300};
    const auto& cs = sim.wall_contacts();
    r.force = std::max(r.force, std::abs((cs.empty() ? 0.0 : cs[0].normal_force) - m * g) / (0.5 * m * g));
    if (k < steps / 4) early = std::max(early, ke);
    if (k >= steps - steps / 4) late = std::max(late, ke);
  }
  r.energy = late / early;
  return r;
}

}  // namespace

// Each model's critical_time_step against the measured onset on a persistent contact, e = 0.9,
// 0.5, 0.1 (the paper's model at alpha = e^2/2), at 0.97 and 1.03 of the formula's step:
//  - viscoelastic: below, the oscillation is damped out (kinetic energy ratio 1e-19 .. 1e-21
//    measured); above, it no longer decays (ratio ~1). The classic central-difference limit
//    (2/omega)(sqrt(1 + z^2) - z), which the code used before, is 23 % (e = 0.5) to 56 %
//    (e = 0.1) beyond this scheme's and fails here;
//  - Walton: below, the bead stays on its elastic line (the stiffest branch, k1/e^2); above, it
//    leaves it (onset measured at 1.01 for all three e);
//  - the paper's model: its formula uses the single-contact 2a slope; the bead unloads on a new,
//    softer 2a at each reversal and reloads at k(1), so no growth appears below the formula
//    (energy ratio <= 1) and the onset lies above it (1.13 at e = 0.9; none up to 2x at e = 0.5
//    and 0.1, where the bead sinks onto the soft 2b): conservative there.
using Models = std::tuple<Viscoelastic, Walton, Pournin, PourninGross>;
BOOST_AUTO_TEST_CASE_TEMPLATE(critical_step_against_measured_onset, Model, Models) {
  for (double e : {0.9, 0.5, 0.1}) {
    ContactSpec spec{e, e, 1e-4, 0.5, 0.5 * e * e};
    const auto p = Model::Params::calibrate(spec, false);
    const double crit = Model::critical_time_step(p, false);
    const Growth below = bead_growth<Model>(spec, 0.97 * crit, 4000), above = bead_growth<Model>(spec, 1.03 * crit, 4000);
    BOOST_TEST_MESSAGE(Model::name << " e = " << e << ": at 0.97 x critical force " << below.force << " energy " << below.energy
                                   << "; at 1.03 force " << above.force << " energy " << above.energy);
    BOOST_TEST_INFO(Model::name << " e = " << e);
    if constexpr (std::is_same_v<Model, Viscoelastic>) {
      BOOST_CHECK_LT(below.energy, 1e-12);
      BOOST_CHECK_GT(above.energy, 0.1);
    } else if constexpr (std::is_same_v<Model, Walton>) {
      BOOST_CHECK_LE(below.force, 1.0 + 1e-6);
      BOOST_CHECK_GT(above.force, 1.05);
    } else {
      BOOST_CHECK_LE(below.energy, 1.0 + 1e-3);
      BOOST_CHECK_LE(above.energy, 1.0 + 1e-3);
    }
  }
}

namespace {

// Wall | light grain (at rest, touching) | heavy grain falling on it, or heavy | light | heavy
// closing in: the light grain has two contacts, each with m_eff -> m_light, so its own mode
// reaches omega^2 = 2 kappa as the mass ratio grows, the scene bound with 2 contacts per grain.
// Elastic (e = 1): the run returns KE(end)/KE(start), 1 when the step is stable.
struct Squeeze : SceneTraits {
  static constexpr bool rotation = false;
  static constexpr bool tangential = false;
  static constexpr bool walls = true;
  using Neighbours = AllPairs;
};

template <class Model>
double squeeze_energy_ratio(const ContactSpec& spec, double ratio, bool wall, double dt) {
  const auto p = Model::Params::calibrate(spec, false);
  Simulator<Model, Squeeze> sim(p, dt);
  // speed: a largest overlap of about 1 % of R whatever the ratio (the heavy grain's energy
  // goes into the two springs in series, stiffness kappa m / 2)
  const double R = 0.005, m = 1e-3, M = ratio * m, v = 0.01 * R * (pi / spec.t_c) / std::sqrt(2 * (1 + ratio));
  if (wall) {
    sim.walls.push_back(Wall{Vec3::Zero(), Vec3::UnitZ(), 4 * R});
    sim.particles.add(Vec3(0, 0, R), R, m);
    sim.particles.add(Vec3(0, 0, 3 * R), R, M, Vec3(0, 0, -v));
  } else {
    sim.particles.add(Vec3(0, 0, -2 * R), R, M, Vec3(0, 0, 0.5 * v));  // not symmetric: the light grain's mode is excited
    sim.particles.add(Vec3(0, 0, 0), R, m);
    sim.particles.add(Vec3(0, 0, 2 * R), R, M, Vec3(0, 0, -v));
  }
  const double ke0 = sim.kinetic_energy();
  // until every grain moves apart and no contact is left (or 2000 single contact durations)
  for (long k = 0; k < static_cast<long>(2e4 * spec.t_c / dt); ++k) {
    sim.step();
    const double ke = sim.kinetic_energy();
    if (!std::isfinite(ke) || ke > 1e3 * ke0) return 1e3;
    if (sim.pair_contacts().empty() && sim.wall_contacts().empty() && k > 10) {
      const auto& V = sim.particles.v;
      const bool apart = wall ? (V[0].z() >= 0 && V[1].z() > V[0].z()) : (V[0].z() < V[1].z() && V[1].z() < V[2].z());
      if (apart) return ke / ke0;
    }
  }
  return sim.kinetic_energy() / ke0;
}

}  // namespace

// The scene bound (src/integrator.hpp): omega_max^2 <= (largest number of contacts of a grain)
// x kappa, here 2. Elastic squeezes (energy must come out unchanged), mass ratios 1 .. 1e6, steps
// f times the bound's critical step. Measured (KE out / KE in):
//  - at the allowed step (f = 0.15): within 1.002 (wall) and 1.005 (heavy-light-heavy) at ratio
//    1, 1.0001 from ratio 100 on; up to f = 0.95: within 1.01 from ratio 100 on, while equal
//    masses gain up to 43 % from contacts switching on and off (the single collision's effect,
//    tests/test_collision.cpp), not from instability;
//  - at f = sqrt 2, the single-contact limit the check used before: the wall squeeze gains a
//    factor 1000 or goes through (RunFailure) from ratio 100 on, heavy-light-heavy from 1e4 on.
BOOST_AUTO_TEST_CASE(scene_bound_mass_ratios) {
  const ContactSpec spec{1.0, 1.0, 1e-4, 0.5, 1.0};
  const auto p = Viscoelastic::Params::calibrate(spec, false);
  const double crit = Viscoelastic::critical_time_step(p, false, 2);
  BOOST_CHECK_CLOSE_FRACTION(crit * std::sqrt(2.0), Viscoelastic::critical_time_step(p, false), 1e-12);
  for (bool wall : {true, false})
    for (double ratio : {1.0, 1e2, 1e4, 1e6}) {
      auto gain = [&](double f) {
        try { return squeeze_energy_ratio<Viscoelastic>(spec, ratio, wall, f * crit); } catch (const RunFailure&) { return 1e3; }
      };
      BOOST_TEST_INFO((wall ? "wall" : "heavy-light-heavy") << ", mass ratio " << ratio);
      BOOST_CHECK_LE(gain(0.15), wall ? 1.003 : 1.006);
      if (ratio >= 1e2)
        for (double f : {0.5, 0.8, 0.95}) {
          BOOST_TEST_INFO("f = " << f);
          BOOST_CHECK_LE(gain(f), 1.015);
        }
      if (ratio >= (wall ? 1e2 : 1e4)) BOOST_CHECK_GE(gain(std::sqrt(2.0)), 100.0);
    }
}

// The 1000-bead column at l_i = 0 (cases/column), elastic, over a fixed window: its beads do
// not come apart within minutes of run time (e = 0.9: 4.8e6 steps, 24 s simulated, still one
// block), so the test follows the mechanical energy KE + sum of the contacts' stored energy
// over 6000 steps (about two passes of the compression wave up the column at the bound) and
// returns its largest value over its initial one.
template <class Integrator>
double column_energy_growth(double f, long steps) {
  column::Config c;
  c.beads = 1000;
  c.spec = ContactSpec{1.0, 1.0, 1e-4, 0.5, 1.0};
  const auto p = Viscoelastic::Params::calibrate(c.spec, false);
  column::ColumnSimulator<Viscoelastic, Integrator> sim(p, f * Viscoelastic::critical_time_step(p, false, 2));
  const double R = c.radius;
  sim.walls.push_back(Wall{Vec3::Zero(), Vec3::UnitZ(), 4 * R});
  for (int k = 0; k < c.beads; ++k) sim.particles.add(Vec3(0, 0, R + k * 2 * R), R, c.mass, Vec3(0, 0, c.v0));
  const double e0 = sim.kinetic_energy();
  double worst = 1;
  for (long k = 0; k < steps; ++k) {
    sim.step();
    double e = sim.kinetic_energy();
    for (const auto& x : sim.pair_contacts()) e += x.normal.ledger.stored;
    for (const auto& x : sim.wall_contacts()) e += x.normal.ledger.stored;
    if (!std::isfinite(e)) return 1e300;
    worst = std::max(worst, e / e0);
    if (worst > 1e6) return worst;
  }
  return worst;
}

// Measured (largest energy / initial over the window, f = dt / the bound's critical step, 2
// contacts per bead): 1.00001 at the allowed step f = 0.15, 1.0002 at 0.5, 1.0026 at 0.99;
// beyond it the chain's shortest mode blows up at once: beads go through each other at step 313
// (f = 1.01), 65 (1.05), 18 (1.1), 10 (sqrt 2, the single-contact limit the check used before).
// The linear onset is the bound to 1 %. Between 0.8 and 0.95 the run fails too, but late (after
// 3000 - 4700 steps, 1200 - 1700 t_c): contacts that open and close behind the wave gain energy
// at each closing (tests/test_collision.cpp, large_steps_gain_energy_at_collisions), which
// compounds over the column; the 0.15 of the allowed step is far from it.
BOOST_AUTO_TEST_CASE(scene_bound_column_of_1000) {
  auto growth = [](double f, long steps) {
    try { return column_energy_growth<VelocityVerlet>(f, steps); } catch (const RunFailure&) { return 1e300; }
  };
  BOOST_CHECK_LE(growth(0.15, 6000), 1.0 + 1e-4);
  BOOST_CHECK_LE(growth(0.5, 6000), 1.0 + 1e-3);
  BOOST_CHECK_LE(growth(0.99, 6000), 1.0 + 1e-2);
  for (double f : {1.01, 1.05, std::sqrt(2.0)}) {
    BOOST_TEST_INFO("f = " << f);
    BOOST_CHECK_GE(growth(f, 400), 1e6);
  }
  // and the event-aware policy (the cases' default) has the same limit
  BOOST_CHECK_LE(column_energy_growth<EventVerlet>(0.5, 6000), 1.0 + 1e-3);
  BOOST_CHECK_GE(growth(1.05, 400), 1e6);
}

// The 3D scenes' bound (Simulator::scene_bound, src/integrator.hpp): the largest grain load,
// Gershgorin's row sum of M^-1/2 K M^-1/2 in units of one contact's omega^2. Analytic values:
// a grain among 12 equal neighbours (the FCC shell, each overlapping by 1e-4 R) carries 12; a
// wall contact adds 1; a grain lighter than its partner by rho carries
// share(rho) = (1 + sqrt rho)/(1 + rho) (largest 1.2071 at rho = 3 - 2 sqrt 2), the heavy one
// share(1/rho). The centre is the last grain added, so its contacts sit in the other grains'
// rows: a load booked on the row's grain only would leave it at 0. And the check: at a step
// between the scene's allowed step (half the limit at load 12) and the single contact's
// (omega dt <= 0.3) the run stops with RunFailure naming the load; just below, it runs.
struct Cluster : SceneTraits {
  static constexpr bool walls = true;
};
BOOST_AUTO_TEST_CASE(scene_load_of_a_cluster) {
  const ContactSpec spec{0.9, 0.9, 1e-4, 0.5, 1.0};
  const auto p = Viscoelastic::Params::calibrate(spec, true);
  const double R = 0.005, m = 0.01, d = 2 * R * (1 - 0.5e-4);
  auto cluster = [&](double dt) {
    auto sim = std::make_unique<Simulator<Viscoelastic, Cluster>>(p, dt);
    for (int a = -1; a <= 1; ++a)
      for (int b = -1; b <= 1; ++b)
        for (int c = -1; c <= 1; ++c)
          if (std::abs(a) + std::abs(b) + std::abs(c) == 2)  // the 12 FCC neighbours at distance d
            sim->particles.add(Vec3(a, b, c) * (d / std::sqrt(2.0)), R, m);
    sim->particles.add(Vec3::Zero(), R, m);
    sim->step();
    return sim;
  };
  const double single = allowed_time_step(Viscoelastic::critical_time_step(p, true));
  const double scene12 = scene_fraction * Viscoelastic::critical_time_step(p, true, 12);
  BOOST_REQUIRE_LT(scene12, 0.95 * single);  // a window where only the scene check refuses
  {
    const auto sim = cluster(0.9 * scene12);
    const auto b = sim->scene_bound();
    BOOST_CHECK_CLOSE_FRACTION(b.load, 12.0, 1e-12);
    BOOST_CHECK_EQUAL(b.grain, 12u);
    BOOST_CHECK_CLOSE_FRACTION(b.allowed_dt, scene12, 1e-12);
    BOOST_CHECK_NO_THROW(sim->require_stable_scene());
  }
  {
    const auto sim = cluster(0.5 * (scene12 + single));
    BOOST_CHECK_EXCEPTION(sim->require_stable_scene(), RunFailure, [](const RunFailure& e) {
      return std::string(e.what()).find("contact load of 12 ") != std::string::npos &&
             std::string(e.what()).find("--dt") != std::string::npos;
    });
  }
  // Unequal masses and a wall: a light grain (mass rho m) on a heavy one resting on a wall.
  const double rho = 3 - 2 * std::sqrt(2.0);
  Simulator<Viscoelastic, Cluster> sim(p, 0.5 * scene12);
  sim.walls.push_back(Wall{Vec3::Zero(), Vec3::UnitZ(), 10 * R});
  sim.particles.add(Vec3(0, 0, R * (1 - 1e-4)), R, m);
  sim.particles.add(Vec3(0, 0, R * (3 - 3e-4)), R, rho * m);
  sim.step();
  const auto b = sim.scene_bound();
  const double light = (1 + std::sqrt(rho)) / (1 + rho), heavy = (1 + std::sqrt(1 / rho)) / (1 + 1 / rho) + 1;
  BOOST_CHECK_CLOSE_FRACTION(light, 1.20710678, 1e-8);
  BOOST_CHECK_CLOSE_FRACTION(b.load, std::max(light, heavy), 1e-12);
  BOOST_CHECK_EQUAL(b.grain, heavy > light ? 0u : 1u);
  // Before a run (the LAMMPS adapter): at most 14 equal neighbours (cap area: 2/(1 - cos 30
  // degrees) = 14.9; 12 is the kissing number), more around a larger grain; the largest share.
  BOOST_CHECK_EQUAL(contacts_bound(R, R), 14);
  BOOST_CHECK_EQUAL(contacts_bound(R, 3 * R), 62);  // 2/(1 - sqrt(1 - 1/16)) = 62.98
  BOOST_CHECK_CLOSE_FRACTION(largest_share(m, m), 1.0, 1e-12);
  BOOST_CHECK_CLOSE_FRACTION(largest_share(0.01 * m, m), light, 1e-12);
  BOOST_CHECK_CLOSE_FRACTION(largest_share(0.5 * m, m), (1 + std::sqrt(0.5)) / 1.5, 1e-12);
}

// The column's beads each touch two others (the lowest the plate): the measured load is the
// n = 2 the column's check takes (and whose limit the 1000-bead column meets to 1 %, above).
BOOST_AUTO_TEST_CASE(scene_load_of_the_column) {
  column::Config c;
  c.beads = 10;
  c.spec = ContactSpec{0.9, 1.0, 1e-4, 0.5, 1.0};
  const auto p = Viscoelastic::Params::calibrate(c.spec, false);
  column::ColumnSimulator<Viscoelastic> sim(p, 1e-6);
  const double R = c.radius;
  sim.walls.push_back(Wall{Vec3::Zero(), Vec3::UnitZ(), 4 * R});
  for (int k = 0; k < c.beads; ++k) sim.particles.add(Vec3(0, 0, R * (1 - 1e-4) + k * 2 * R * (1 - 1e-4)), R, c.mass);
  sim.step();
  const auto b = sim.scene_bound();
  BOOST_CHECK_CLOSE_FRACTION(b.load, 2.0, 1e-12);
  BOOST_CHECK_CLOSE_FRACTION(b.allowed_dt, scene_fraction * Viscoelastic::critical_time_step(p, false, 2), 1e-12);
}

// The paper's model weighs a contact by its 2a slope over the one its critical step assumes
// (Pournin::stiffness_excess): 1 off the 2a line and for a single contact's own 2a, k2a over
// that slope above it; the scene bound takes the excess into the load. Two grains on one
// unloading: the excess is the single contact's, 1 (to round-off), the load 1; the same
// contact with its 2a slope set 5 times steeper weighs 5/1.306 on each grain.
BOOST_AUTO_TEST_CASE(scene_load_weighs_the_paper_s_steep_unloadings) {
  const ContactSpec spec{0.9, 0.9, 1e-4, 0.5, 0.405};  // mu 0.5, alpha e^2/2
  const auto p = Pournin::Params::calibrate(spec, true);
  const double own = Pournin::resolved_k2a_ratio(p.alpha, p.e2n);
  Pournin::NormalState s{};
  BOOST_CHECK_EQUAL(Pournin::stiffness_excess(p, s, 0.01), 1.0);  // loading
  s.unloading = true;
  s.branch = Branch::unloading;
  s.k2a = 5 * p.k1n * 0.01;
  BOOST_CHECK_CLOSE_FRACTION(Pournin::stiffness_excess(p, s, 0.01), 5 / own, 1e-12);
  s.branch = Branch::final_elastic;  // below the knee: 2b, softer
  BOOST_CHECK_EQUAL(Pournin::stiffness_excess(p, s, 0.01), 1.0);

  const double R = 0.005, m = 0.01, v = 0.2;
  Simulator<Pournin, Cluster> sim(p, spec.t_c / 100);
  sim.particles.add(Vec3(0, 0, 0), R, m, Vec3(v / 2, 0, 0));
  sim.particles.add(Vec3(2 * R + 1e-9, 0, 0), R, m, Vec3(-v / 2, 0, 0));
  bool seen = false;
  for (int k = 0; k < 300 && !seen; ++k) {
    sim.step();
    const auto& cs = sim.pair_contacts();
    if (cs.empty() || !cs[0].normal.unloading || cs[0].normal.branch != Branch::unloading) continue;
    seen = true;
    const auto b = sim.scene_bound();
    BOOST_CHECK_CLOSE_FRACTION(b.stiffness_excess, 1.0, 1e-9);
    BOOST_CHECK_CLOSE_FRACTION(b.load, 1.0, 1e-9);
  }
  BOOST_CHECK(seen);
}

// In a column at l_i = 0 the gross reading's unloadings get steeper than a single contact's
// (README: k(2a) up to 3.6 k(1) against 1.306): the scene bound's load must then be the
// excess-weighted count, recomputed here from the contact records (equal beads: share 1; the
// plate: 1), every 10 steps over the first 3000.
BOOST_AUTO_TEST_CASE(scene_load_of_a_column_with_steep_unloadings) {
  column::Config c;
  c.beads = 10;
  c.spec = ContactSpec{0.9, 1.0, 1e-4, 0.5, 0.5};
  const auto p = PourninGross::Params::calibrate(c.spec, false);
  column::ColumnSimulator<PourninGross> sim(p, c.spec.t_c / 200);
  const double R = c.radius;
  sim.walls.push_back(Wall{Vec3::Zero(), Vec3::UnitZ(), 4 * R});
  for (int k = 0; k < c.beads; ++k) sim.particles.add(Vec3(0, 0, R + k * 2 * R), R, c.mass, Vec3(0, 0, c.v0));
  double largest = 1;
  for (int k = 0; k < 3000; ++k) {
    sim.step();
    if (k % 10) continue;
    std::vector<double> load(sim.particles.size(), 0.0);
    auto w = [&](const auto& x) { return std::max(1.0, PourninGross::stiffness_excess(p, x.normal, x.m_eff)); };
    for (const auto& x : sim.pair_contacts()) { load[x.i] += w(x); load[x.j] += w(x); }
    for (const auto& x : sim.wall_contacts()) load[x.i] += w(x);
    const auto b = sim.scene_bound();
    BOOST_REQUIRE_CLOSE_FRACTION(b.load, *std::max_element(load.begin(), load.end()), 1e-12);
    largest = std::max(largest, b.stiffness_excess);
  }
  BOOST_CHECK_GT(largest, 1.5);  // the case is exercised
}

// The 2a cap of the scenes (src/integrator.hpp, cap_unloading_slope): the steepest unloading
// slope whose mode, with `contacts` such contacts loading one grain, the step still takes at
// omega sqrt(contacts) dt = 2 cap_fraction, 0.9 of velocity Verlet's limit 2. Checked on the
// mode itself, per unit effective mass, for loads from a single contact to the 14 of the bound
// (Eq. 28 gives k1n = k1t, so one direction stands for both).
BOOST_AUTO_TEST_CASE(cap_of_the_2a_slope_at_the_scene_load) {
  const auto p = Pournin::Params::calibrate(ContactSpec{0.9, 0.5, 1e-4, 0.5, 0.405, 0.2});
  for (double contacts : {1.0, 2.0, 9.5, 14.0})
    for (double dt : {1e-6, 4e-6}) {
      auto q = p;
      cap_unloading_slope(q, dt, contacts);
      const double k_cap = q.k2a_cap * std::max(q.k1n, q.k1t);
      BOOST_TEST_INFO(contacts << " contacts, dt " << dt);
      BOOST_CHECK_CLOSE_FRACTION(std::sqrt(k_cap * contacts) * dt, 2 * 0.9, 1e-12);
    }
}
