// The contact loop runs on OpenMP threads; the result must not depend on how many.
#define BOOST_TEST_MODULE threads
#include <boost/test/unit_test.hpp>

#include <omp.h>

#include <random>

#include "models/pournin.hpp"
#include "models/viscoelastic.hpp"
#include "src/simulator.hpp"

using namespace dem;

namespace {
struct Heap : SceneTraits {
  static constexpr bool walls = true, gravity = true;
};

// A 16^3 lattice of slightly overlapping grains (about 12 000 contacts, above the threshold at
// which the loop is threaded), jostled at random, on a floor, for 30 steps.
template <class Model>
std::vector<Vec3> run(int threads) {
  omp_set_num_threads(threads);
  ContactSpec s;
  s.e_n = 0.8; s.e_t = 0.7; s.t_c = 1e-4; s.mu = 0.3; s.alpha = 0.5; s.alpha_t = 0.4;
  Simulator<Model, Heap> sim(Model::Params::calibrate(s), 1e-4 / 100);
  sim.gravity = Vec3(0, 0, -9.81);
  sim.walls.push_back(Wall{Vec3::Zero(), Vec3::UnitZ(), 1.0});
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double R = 1e-3, a = 1.998 * R;
  for (int i = 0; i < 16; ++i)
    for (int j = 0; j < 16; ++j)
      for (int k = 0; k < 16; ++k)
        sim.particles.add(Vec3(i * a, j * a, 0.9999 * R + k * a), R, 1e-5,
                          Vec3(0.01 * u(rng), 0.01 * u(rng), 0.01 * u(rng)), Vec3(u(rng), u(rng), u(rng)));
  for (int n = 0; n < 30; ++n) sim.step();
  BOOST_REQUIRE_GT(sim.pair_slots(), 8192u);  // the slot loop runs on the threads
  BOOST_TEST_MESSAGE(sim.pair_contacts().size() << " grain contacts, " << sim.wall_contacts().size() << " on the floor");
  std::vector<Vec3> out = sim.particles.x;
  out.insert(out.end(), sim.particles.w.begin(), sim.particles.w.end());
  return out;
}
}  // namespace

using Models = std::tuple<Viscoelastic, Pournin>;
BOOST_AUTO_TEST_CASE_TEMPLATE(bitwise_same_for_one_and_two_threads, Model, Models) {
  const auto one = run<Model>(1), two = run<Model>(2);
  BOOST_REQUIRE_EQUAL(one.size(), two.size());
  std::size_t differ = 0;
  for (std::size_t k = 0; k < one.size(); ++k) differ += one[k] != two[k];
  BOOST_CHECK_EQUAL(differ, 0u);
}
