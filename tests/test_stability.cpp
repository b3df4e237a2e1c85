// Stability on stiff and extreme cases (issue 8): each model's critical step and the scene bound
// (src/integrator.hpp) against the measured onset of energy growth, and the round-off refusals.
#define BOOST_TEST_MODULE stability
#include <boost/test/unit_test.hpp>

#include <iostream>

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
