// Dense 3D scenes: the neighbour grid, periodic images, re-sorting and threads.
//
// The reference is the brute-force AllPairs policy (every pair, nearest periodic image). On a
// random polydisperse periodic packing with a few large grains, jostled so that the lists are
// rebuilt many times, CellGrid must find exactly the contacts AllPairs finds, step by step,
// and carry exactly the same histories; without re-sorting the two runs must be bitwise the
// same (the active contacts are the same slots in the same order, and inactive slots add
// nothing). Re-sorting the grains in memory changes only the order of the sums: the same
// contacts, histories equal to round-off, trajectories that stay within a bound we measure.
#define BOOST_TEST_MODULE dense
#include <boost/test/unit_test.hpp>

#include <omp.h>

#include <algorithm>
#include <map>
#include <random>
#include <set>

#include "models/pournin.hpp"
#include "models/viscoelastic.hpp"
#include "models/walton.hpp"
#include "src/simulator.hpp"

using namespace dem;

namespace {

template <class N>
struct Periodic : SceneTraits {
  static constexpr bool gravity = true, walls = true;
  static constexpr std::array<bool, 3> periodic{true, true, false};
  using Neighbours = N;
};
template <class N>
struct Forceless : Periodic<N> {  // the benchmark's choice: pair forces kept only for the gather
  static constexpr bool contact_forces = false;
};
template <class N>
struct Booked : Periodic<N> {  // the impact's choice: every kick's work booked per contact
  static constexpr bool energy_ledger = true;
};
template <class N>
struct Walled : SceneTraits {  // a box of five walls
  static constexpr bool gravity = true, walls = true;
  using Neighbours = N;
};

// n grains of radius R0 (1 +- 0.05) in an L x L box over a floor (periodic sideways, or
// walled), on a simple cubic lattice of spacing 2 R0 (10 x 10 per layer), jittered: about half
// the lattice neighbours overlap, by up to a tenth of R0. Random velocities (0.5 m/s) and
// spins; `large` grains of radius 3 R0 above them; gravity.
//   Gentle (gentle_lattice): velocities, spins and jitter a twentieth of those, radii 0.95 R0
// (1 +- 0.05), the lowest layer 0.05 R0 lower: nothing overlaps at first (gaps of 0.005 -
// 0.195 R0), grains touch at a few cm/s. Those grains are made by one function, not a
// template: two simulators of different types compared bit for bit must start from the same
// bits, and two instances of the same arithmetic with factors known only at run time were
// contracted into FMA differently by the mutation runner's -O1 builds (before the build
// turned contraction off; one maker keeps it so whatever a compiler does).
struct Start {
  Vec3 x;
  double R, m;
  Vec3 v, w;
};
void put(std::vector<Start>& out, const Vec3& x, double R, double m, const Vec3& v, const Vec3& w) {
  out.push_back(Start{x, R, m, v, w});
}
[[gnu::noinline]] std::vector<Start> gentle_lattice(int n, int large, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0), sym(-1.0, 1.0);
  const double R0 = 1e-3, L = 20 * R0, a = L / 10;
  std::vector<Start> out;
  auto add = [&](const Vec3& x, double R) {
    const double m = 2500 * 4.0 / 3.0 * pi * R * R * R;
    put(out, x, R, m, 0.025 * Vec3(sym(rng), sym(rng), sym(rng)), 2.5 * Vec3(sym(rng), sym(rng), sym(rng)));
  };
  for (int k = 0; k < n; ++k) {
    const int ix = k % 10, iy = k / 10 % 10, iz = k / 100;
    const Vec3 jitter = 0.0005 * R0 * Vec3(sym(rng), sym(rng), sym(rng));
    add(Vec3((ix + 0.5) * a, (iy + 0.5) * a, R0 + iz * a) + jitter, 0.95 * R0 * (1 + 0.05 * sym(rng)));
  }
  const double top = 1.05 * R0 + (n / 100 + 1) * a;
  for (int k = 0; k < large; ++k)
    add(Vec3(3 * R0 + (L - 6 * R0) * u01(rng), 3 * R0 + (L - 6 * R0) * u01(rng), top + 3 * R0 + 6.5 * R0 * k), 3 * R0);
  return out;
}
template <class Sim>
void fill(Sim& sim, int n, int large, std::uint32_t seed, bool gentle = false) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0), sym(-1.0, 1.0);
  const double R0 = 1e-3, L = 20 * R0, a = L / 10;
  sim.box.lo = Vec3(0, 0, 0);
  sim.box.hi = Vec3(L, L, 1.0);
  sim.gravity = Vec3(0, 0, -9.81);
  sim.walls.push_back(Wall{Vec3::Zero(), Vec3::UnitZ(), L});
  if (!Sim::any_periodic) {
    sim.walls.push_back(Wall{Vec3::Zero(), Vec3::UnitX(), L});
    sim.walls.push_back(Wall{Vec3::Zero(), Vec3::UnitY(), L});
    sim.walls.push_back(Wall{Vec3(L, L, 0), -Vec3::UnitX(), L});
    sim.walls.push_back(Wall{Vec3(L, L, 0), -Vec3::UnitY(), L});
  }
  if (gentle) {
    for (const Start& g : gentle_lattice(n, large, seed)) sim.particles.add(g.x, g.R, g.m, g.v, g.w);
    return;
  }
  auto add = [&](const Vec3& x, double R) {
    const double m = 2500 * 4.0 / 3.0 * pi * R * R * R;
    sim.particles.add(x, R, m, 0.5 * Vec3(sym(rng), sym(rng), sym(rng)), 50 * Vec3(sym(rng), sym(rng), sym(rng)));
  };
  for (int k = 0; k < n; ++k) {
    const int ix = k % 10, iy = k / 10 % 10, iz = k / 100;
    const Vec3 jitter = 0.01 * R0 * Vec3(sym(rng), sym(rng), sym(rng));
    add(Vec3((ix + 0.5) * a, (iy + 0.5) * a, 1.05 * R0 + iz * a) + jitter, R0 * (1 + 0.05 * sym(rng)));
  }
  const double top = 1.05 * R0 + (n / 100 + 1) * a;
  for (int k = 0; k < large; ++k)
    add(Vec3(3 * R0 + (L - 6 * R0) * u01(rng), 3 * R0 + (L - 6 * R0) * u01(rng), top + 3 * R0 + 6.5 * R0 * k), 3 * R0);
}

ContactSpec spec() {
  ContactSpec s;
  s.e_n = 0.8; s.e_t = 0.7; s.t_c = 1e-4; s.mu = 0.4; s.alpha = 0.5; s.alpha_t = 0.4;
  return s;
}

// A contact seen from outside: the pair of ids and its state.
struct Seen {
  Vec3 spring, u;
  double overlap;
};
template <class Sim>
std::map<std::pair<std::uint32_t, std::uint32_t>, Seen> contacts_by_id(const Sim& sim) {
  std::map<std::pair<std::uint32_t, std::uint32_t>, Seen> m;
  const auto& id = sim.particles.id;
  for (const auto& c : sim.pair_contacts()) {
    const auto a = id[c.i], b = id[c.j];
    BOOST_REQUIRE_LT(a, b);  // rows are owned by the smaller id
    m[{a, b}] = Seen{c.tangential.overlap, c.u, c.overlap};
  }
  return m;
}

// Positions compared modulo the period (a grain may have been wrapped back into the box by one
// run's neighbour build and not yet by the other's).
template <class Sim>
double distance(const Sim& sim, const Vec3& a, const Vec3& b) {
  Vec3 d = a - b;
  for (int k = 0; k < 3; ++k)
    if (Sim::periodic[k]) d[k] -= sim.box.length()[k] * std::round(d[k] / sim.box.length()[k]);
  return d.norm();
}

template <class Model, template <class> class Scene>
void same_contacts_as_all_pairs(long resort_every, double spring_tol, double x_tol, bool gentle = false,
                                long min_builds = 6, std::size_t min_compared = 40000) {
  const double dt = gentle ? 2e-6 : 1e-6;  // gentle: t_c / 50, the benchmark's step
  const int steps = gentle ? 8000 : 1000;   // 16 ms: the layers land on the floor and on each other
  Simulator<Model, Scene<CellGrid>> grid(Model::Params::calibrate(spec()), dt);
  Simulator<Model, Scene<AllPairs>> brute(Model::Params::calibrate(spec()), dt);
  fill(grid, 600, 3, 7, gentle);
  fill(brute, 600, 3, 7, gentle);
  grid.skin = 0.05e-3;
  brute.skin = 0.0;  // rebuilt every step: candidates are exactly the overlapping pairs
  grid.resort_every = resort_every;
  std::size_t compared = 0, max_contacts = 0;
  double worst_spring = 0, worst_x = 0;
  double fastest = 0;
  for (int step = 0; step < steps; ++step) {
    grid.step();
    brute.step();
    const auto a = contacts_by_id(grid), b = contacts_by_id(brute);
    BOOST_REQUIRE_EQUAL(a.size(), b.size());
    for (const auto& [key, s] : a) {
      const auto it = b.find(key);
      BOOST_REQUIRE(it != b.end());
      worst_spring = std::max(worst_spring, (s.spring - it->second.spring).norm());
      ++compared;
    }
    max_contacts = std::max(max_contacts, a.size());
    for (const Vec3& v : grid.particles.v) fastest = std::max(fastest, v.norm());
  }
  for (std::size_t k = 0; k < grid.particles.size(); ++k)
    worst_x = std::max(worst_x, distance(grid, grid.particles.x[k], brute.particles.x[brute.index_of(grid.particles.id[k])]));
  BOOST_TEST_MESSAGE(Model::name << (Simulator<Model, Scene<CellGrid>>::any_periodic ? " periodic" : " walled")
                                 << ", resort every " << resort_every << ": " << grid.neighbour_builds()
                                 << " grid builds, " << grid.near_builds() << " near lists, up to "
                                 << max_contacts << " contacts, " << compared
                                 << " compared; largest spring difference " << worst_spring
                                 << " m, largest position difference " << worst_x << " m; fastest grain "
                                 << fastest << " m/s");
  BOOST_CHECK_GE(grid.neighbour_builds(), min_builds);  // the lists were rebuilt, histories moved
  // The near list (Simulator::build_near) was made again between builds, so the pair loop
  // visited only part of the rows, and still found every contact the reference found (whose
  // skin 0 makes its near list the whole rows).
  BOOST_CHECK_GT(grid.near_builds(), 2 * grid.neighbour_builds());
  BOOST_CHECK_LT(grid.near_slots(), grid.pair_slots());
  BOOST_CHECK_GE(compared, min_compared);
  BOOST_CHECK_LE(worst_spring, spring_tol);
  BOOST_CHECK_LE(worst_x, x_tol);
}

}  // namespace

// Walls, no periodic wrap: the active contacts are the same slots in the same order, so the
// runs are bitwise the same.
BOOST_AUTO_TEST_CASE(grid_finds_the_contacts_of_all_pairs) {
  same_contacts_as_all_pairs<Walton, Walled>(0, 0.0, 0.0);
  same_contacts_as_all_pairs<Pournin, Walled>(0, 0.0, 0.0);
}

// Periodic: positions are wrapped back into the box at each run's own builds, and
// (x_j - L) + L - x_i differs from x_j - x_i by round-off; re-sorting changes the order of the
// force sums. Both are round-off, 1e-16 of the quantities per step, growing through the
// contact network over 1000 steps (10 t_c): we see up to 3e-16 m on springs of ~1e-6 m and
// 6e-16 m on positions (printed). 1e-13 m and 1e-12 m leave two to three orders of margin and
// still catch any real history mix-up (a spring lost or swapped differs by >= 1e-9 m).
// Slow grains (fill's gentle case: at most 2.5 cm/s at first, the benchmark bed's largest
// speed is about 3 cm/s): the layers land on the floor and on each other under gravity at up to
// 17 cm/s over 8000 steps of t_c/50 (printed: 65 row builds, 338 near lists, up to 144
// contacts). The near list's skin follows the largest speed (Simulator::choose_near_skin),
// thinner than its cap below 7 cm/s, and the lists are made again from the drifts' bound on
// how far grains went. A bound too small (the squared speed for the speed) skips pairs that
// close in; the fast packings above let that through.
BOOST_AUTO_TEST_CASE(slow_grains_near_list_finds_the_contacts_of_all_pairs) {
  same_contacts_as_all_pairs<Viscoelastic, Walled>(0, 0.0, 0.0, true, 10, 100000);
}

BOOST_AUTO_TEST_CASE(periodic_grid_and_resorting_change_only_round_off) {
  same_contacts_as_all_pairs<Walton, Periodic>(0, 1e-13, 1e-12);
  same_contacts_as_all_pairs<Viscoelastic, Periodic>(2, 1e-13, 1e-12);
  same_contacts_as_all_pairs<Pournin, Periodic>(1, 1e-13, 1e-12);
}

// A large grain just above a layer whose box is short along the closed axis z: shifted by the
// box height, the layer's grains would overlap it; along a closed axis there is no image, so
// neither policy may see a contact (the cell grid once did, for large grains only: a projectile
// dropped on a bed whose file gave zhi just above the surface "went through" a floor grain).
template <class N>
std::size_t contacts_under_a_large_grain() {
  Simulator<Walton, Periodic<N>> sim(Walton::Params::calibrate(spec()), 1e-6);
  const double R0 = 1e-3, L = 20 * R0, Lz = 20 * R0;
  sim.box.lo = Vec3::Zero();
  sim.box.hi = Vec3(L, L, Lz);
  for (int k = 0; k < 81; ++k)  // 9 x 9 grains on the floor, 2.2 R0 apart: none touch
    sim.particles.add(Vec3((k % 9 + 0.5) * L / 9, (k / 9 + 0.5) * L / 9, R0), R0, 1e-5, Vec3::Zero());
  // Its lowest point half a radius below the top of the layer's z-image (R0 + Lz + R0).
  sim.particles.add(Vec3(0.5 * L, 0.5 * L, Lz + 2 * R0 + 4 * R0 - 0.5 * R0), 4 * R0, 1e-3, Vec3::Zero());
  sim.step();
  return sim.pair_contact_count();
}
BOOST_AUTO_TEST_CASE(large_grains_see_no_image_along_a_closed_axis) {
  BOOST_CHECK_EQUAL(contacts_under_a_large_grain<AllPairs>(), 0u);
  BOOST_CHECK_EQUAL(contacts_under_a_large_grain<CellGrid>(), 0u);
}

// largest_overlap_ratio (what the impact reports of the deepest moment) is the deepest overlap
// of the contact records, over the smaller radius: on the jittered lattice, whose neighbours
// overlap by up to a tenth of R0, after re-sorting. (Its deepest contact lies inside the box:
// the periodic image is the next test's.)
BOOST_AUTO_TEST_CASE(largest_overlap_ratio_is_the_records_deepest) {
  Simulator<Viscoelastic, Periodic<CellGrid>> sim(Viscoelastic::Params::calibrate(spec()), 1e-6);
  fill(sim, 600, 2, 5);
  sim.skin = 0.5e-3;
  sim.resort_every = 1;
  for (int k = 0; k < 20; ++k) sim.step();
  double deepest = 0.0;
  std::size_t across = 0;
  for (const auto& c : sim.pair_contacts()) {
    deepest = std::max(deepest, c.overlap / std::min(sim.particles.R[c.i], sim.particles.R[c.j]));
    across += c.image != no_image;
  }
  BOOST_REQUIRE_GT(across, 0u);
  BOOST_REQUIRE_GT(deepest, 0.01);
  BOOST_CHECK_EQUAL(sim.largest_overlap_ratio(), deepest);  // the same formula on the same positions
}

// The memory order first cuts the grains in two at the median, across the axis whose cut is
// smallest (two planes along a periodic axis, so its cut counts twice): every grain of the first
// half lies below every grain of the second along that axis. The large grains go last; the
// order is a permutation. Cuts (areas in mm^2): a periodic layer 15 mm deep cuts across z (400
// against 2 x 300; counting the periodic cut once, x would win); a wide periodic layer across x
// (2 x 40 x 5 = 400 against 1600; x before the tie with y); a closed box long in y across y (100
// against 300), its Box left at zero along the closed axes, as it is before a build lays the
// grid (only the grains' extent counts there).
BOOST_AUTO_TEST_CASE(memory_order_cuts_the_grains_in_two_across_the_smallest_cut) {
  struct Case {
    Vec3 L;
    std::array<bool, 3> periodic;
    int axis;
  };
  const Case cases[] = {{Vec3(20, 20, 15), {true, true, false}, 2},
                        {Vec3(40, 40, 5), {true, true, false}, 0},
                        {Vec3(10, 30, 10), {false, false, false}, 1}};
  for (const Case& c : cases) {
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    Particles p;
    const std::size_t n = 3001, large = 3;
    for (std::size_t k = 0; k < n + large; ++k) {
      const Vec3 x(c.L.x() * u(rng) * 1e-3, c.L.y() * u(rng) * 1e-3, c.L.z() * u(rng) * 1e-3);
      p.add(x, k < n ? 0.25e-3 : 2e-3, 1e-6);
    }
    Box box;
    for (int a = 0; a < 3; ++a)
      if (c.periodic[a]) box.hi[a] = c.L[a] * 1e-3;
    const NeighbourQuery q{p, box, c.periodic, 0.05e-3};
    CellGrid::Grid g;
    CellGrid::lay(q, g);
    const std::vector<std::uint32_t> order = CellGrid::space_filling_order(q, g);
    std::vector<std::uint32_t> sorted = order;
    std::sort(sorted.begin(), sorted.end());
    for (std::size_t k = 0; k < sorted.size(); ++k) BOOST_REQUIRE_EQUAL(sorted[k], k);
    for (std::size_t k = n; k < n + large; ++k) BOOST_CHECK_GE(order[k], n);  // large grains last
    double below = -1e300, above = 1e300;
    for (std::size_t k = 0; k < n; ++k) {
      const double xa = p.x[order[k]][c.axis];
      if (k < n / 2) below = std::max(below, xa); else above = std::min(above, xa);
    }
    BOOST_TEST_INFO("box " << c.L.transpose() << " mm, expected cut across axis " << c.axis);
    BOOST_CHECK_LE(below, above);
  }
}

// A contact across the periodic boundary behaves as one inside the box: two grains that meet
// across x = L collide exactly as the same two grains meeting in the middle of the box.
struct Gas : SceneTraits {
  static constexpr std::array<bool, 3> periodic{true, true, true};
  using Neighbours = CellGrid;
};
BOOST_AUTO_TEST_CASE(collision_across_the_periodic_boundary) {
  auto run = [](double x0) {
    Simulator<Viscoelastic, Gas> sim(Viscoelastic::Params::calibrate(spec()), 1e-6);
    const double R = 1e-3, L = 0.02;
    sim.box.hi = Vec3(L, L, L);
    const double m = 1e-5;
    auto wrap = [&](double x) { return x - L * std::floor(x / L); };
    sim.particles.add(Vec3(wrap(x0 - 1.2 * R), 0.5 * L, 0.5 * L), R, m, Vec3(0.1, 0.01, 0), Vec3(0, 0, 10));
    sim.particles.add(Vec3(wrap(x0 + 1.2 * R), 0.5 * L + 0.3 * R, 0.5 * L), R, m, Vec3(-0.1, 0, 0));
    for (int k = 0; k < 4000; ++k) sim.step();
    return std::pair{sim.particles.v, sim.particles.w};
  };
  const auto inside = run(0.01), across = run(0.0);
  for (int k = 0; k < 2; ++k) {
    // Round-off only: the same relative positions, at other absolute positions (1e-18 m at
    // x ~ 1e-2 m, on overlaps of 1e-5 m: 1e-13 of the force, over the ~100 steps of contact).
    BOOST_CHECK_SMALL((inside.first[k] - across.first[k]).norm(), 1e-12);
    BOOST_CHECK_SMALL((inside.second[k] - across.second[k]).norm(), 1e-9);
  }
  BOOST_CHECK_GT((inside.first[0] - Vec3(0.1, 0.01, 0)).norm(), 0.05);  // they did collide
}

// largest_overlap_ratio for a pair that touches only across x = L: 5 % of R, as inside the box.
BOOST_AUTO_TEST_CASE(largest_overlap_ratio_across_the_boundary) {
  auto deepest = [](double x0) {
    Simulator<Viscoelastic, Gas> sim(Viscoelastic::Params::calibrate(spec()), 1e-6);
    const double R = 1e-3, L = 0.02;
    sim.box.hi = Vec3(L, L, L);
    auto wrap = [&](double x) { return x - L * std::floor(x / L); };
    sim.particles.add(Vec3(wrap(x0 - 0.975 * R), 0.5 * L, 0.5 * L), R, 1e-5, Vec3::Zero());
    sim.particles.add(Vec3(wrap(x0 + 0.975 * R), 0.5 * L, 0.5 * L), R, 1e-5, Vec3::Zero());
    sim.step();
    BOOST_REQUIRE_EQUAL(sim.pair_contact_count(), 1u);
    return sim.largest_overlap_ratio();
  };
  const double inside = deepest(0.01), across = deepest(0.0);
  BOOST_CHECK_CLOSE_FRACTION(inside, 0.05, 1e-3);  // one step of 1 us moves them by ~1e-11 m
  BOOST_CHECK_CLOSE_FRACTION(across, inside, 1e-9);  // round-off of positions ~1e-2 m
}

// The same across each face of a box whose sides differ (L, 1.5 L, 2 L): each image is shifted
// by its own axis's length (a cube cannot tell the axes apart). Same round-off bounds.
BOOST_AUTO_TEST_CASE(collision_across_each_face_of_a_box) {
  const double R = 1e-3, L = 0.012;  // 5 x 8 x 10 cells: the grid's limit for two grains
  const Vec3 box(L, 1.5 * L, 2 * L);
  auto run = [&](int a, bool across) {
    Simulator<Viscoelastic, Gas> sim(Viscoelastic::Params::calibrate(spec()), 1e-6);
    sim.box.hi = box;
    const int b = (a + 1) % 3;
    Vec3 c = 0.5 * box, e = Vec3::Zero(), side = Vec3::Zero();
    if (across) c[a] = 0.0;
    e[a] = 1.0;
    side[b] = 0.3 * R;
    auto wrap = [&](Vec3 x) {
      for (int k = 0; k < 3; ++k) x[k] -= box[k] * std::floor(x[k] / box[k]);
      return x;
    };
    sim.particles.add(wrap(c - 1.2 * R * e), R, 1e-5, 0.1 * e + 0.01 * side / R, Vec3(0, 0, 10));
    sim.particles.add(wrap(c + 1.2 * R * e + side), R, 1e-5, -0.1 * e);
    for (int k = 0; k < 4000; ++k) sim.step();
    return std::pair{sim.particles.v, sim.particles.w};
  };
  for (int a = 0; a < 3; ++a) {
    BOOST_TEST_INFO("across the face normal to axis " << "xyz"[a]);
    const auto inside = run(a, false), across = run(a, true);
    for (int k = 0; k < 2; ++k) {
      BOOST_CHECK_SMALL((inside.first[k] - across.first[k]).norm(), 1e-12);
      BOOST_CHECK_SMALL((inside.second[k] - across.second[k]).norm(), 1e-9);
    }
    BOOST_CHECK_GT(std::abs(inside.first[0][a] - 0.1), 0.05);  // they did collide
  }
}

// Positions, then spins, in id order: what two runs compare bit for bit.
template <class Sim>
std::vector<Vec3> positions_and_spins(const Sim& sim) {
  std::vector<Vec3> out(2 * sim.particles.size());
  for (std::size_t k = 0; k < sim.particles.size(); ++k) {
    out[sim.particles.id[k]] = sim.particles.x[k];
    out[sim.particles.size() + sim.particles.id[k]] = sim.particles.w[k];
  }
  return out;
}

// Bitwise the same on one and two threads, with the grid, periodic images, walls and
// re-sorting (the loops' blocks change with the thread count; no sum crosses a block).
// at_start(sim) sees the filled scene before its first step.
template <class Sim, class AtStart>
void run_threaded_scene(Sim& sim, AtStart&& at_start) {
  fill(sim, 9000, 4, 11);  // over the threading thresholds (8192 slots, 8192 grains)
  sim.skin = 0.5e-3;
  sim.resort_every = 3;
  at_start(sim);
  for (int k = 0; k < 150; ++k) sim.step();
  BOOST_REQUIRE_GT(sim.pair_slots(), 8192u);
  BOOST_REQUIRE_GT(sim.particles.size(), 8192u);
}
template <class Model, template <class> class Scene = Periodic>
std::vector<Vec3> threaded_run_uncached(int threads) {
  omp_set_num_threads(threads);
  Simulator<Model, Scene<CellGrid>> sim(Model::Params::calibrate(spec()), 1e-6);
  run_threaded_scene(sim, [](const auto&) {});
  return positions_and_spins(sim);
}

// Each run once per test program: contact_forces_off_changes_nothing compares against the
// one-thread run bitwise_same_for_one_and_two_threads made (30 s of the sanitized suite).
template <class Model, template <class> class Scene = Periodic>
const std::vector<Vec3>& threaded_run(int threads) {
  static std::map<int, std::vector<Vec3>> done;
  auto it = done.find(threads);
  if (it == done.end()) it = done.emplace(threads, threaded_run_uncached<Model, Scene>(threads)).first;
  return it->second;
}

using Models = std::tuple<Viscoelastic, Walton, Pournin>;
BOOST_AUTO_TEST_CASE_TEMPLATE(bitwise_same_for_one_and_two_threads, Model, Models) {
  const auto &one = threaded_run<Model>(1), &two = threaded_run<Model>(2);
  std::size_t differ = 0;
  for (std::size_t k = 0; k < one.size(); ++k) differ += one[k] != two[k];
  BOOST_CHECK_EQUAL(differ, 0u);
}

// The energy ledger's booking (book_kick) runs over the threads by rows: the same bits on one
// and two threads, and the balance KE(t) - KE(0) = gravity work - contact work closes on two
// (a row skipped or booked twice at a block boundary leaves its contacts' work unbalanced: one
// row planted out, 5e-4 of the largest term here).
BOOST_AUTO_TEST_CASE(ledger_bitwise_same_for_one_and_two_threads) {
  struct Books {
    double contact, gravity, ke0, ke;
    std::vector<Vec3> state;
  };
  auto run = [](int threads) {
    omp_set_num_threads(threads);
    Simulator<Viscoelastic, Booked<CellGrid>> sim(Viscoelastic::Params::calibrate(spec()), 1e-6);
    double ke0 = 0;
    run_threaded_scene(sim, [&](const auto& s) { ke0 = s.kinetic_energy(); });
    return Books{sim.contact_work(), sim.gravity_work(), ke0, sim.kinetic_energy(), positions_and_spins(sim)};
  };
  const Books one = run(1), two = run(2);
  BOOST_CHECK_EQUAL(one.contact, two.contact);
  BOOST_CHECK_EQUAL(one.gravity, two.gravity);
  std::size_t differ = 0;
  for (std::size_t k = 0; k < one.state.size(); ++k) differ += one.state[k] != two.state[k];
  BOOST_CHECK_EQUAL(differ, 0u);
  BOOST_REQUIRE_GT(std::abs(two.contact), 1e-3 * two.ke0);  // the contacts did work
  // Round-off: about a million contact-kicks or more (9000 grains, 150 steps, 2 kicks a step),
  // each booked to a few ulps of its own work; their sum's error stays far below 1e-10 of it.
  const double scale = std::max({two.ke0, std::abs(two.contact), std::abs(two.gravity)});
  BOOST_CHECK_LT(std::abs(two.ke - two.ke0 - (two.gravity - two.contact)), 1e-10 * scale);
}

// The wall rows' blocks on two threads (wall_block_begin): a single layer of 95 x 95 grains
// pressed into the floor, so that nearly every row holds a wall contact and a row skipped or
// taken twice at a block boundary changes that grain's force. (In the run above only the
// bottom layer's 100 rows of 9000 touch the floor, and such a slip can miss them.)
std::vector<Vec3> layer_run(int threads) {
  omp_set_num_threads(threads);
  Simulator<Viscoelastic, Periodic<CellGrid>> sim(Viscoelastic::Params::calibrate(spec()), 1e-6);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u01(0.0, 1.0), sym(-1.0, 1.0);
  const double R0 = 1e-3, a = 2.02 * R0;
  const int side = 95;
  sim.box.lo = Vec3::Zero();
  sim.box.hi = Vec3(side * a, side * a, 10 * R0);
  sim.gravity = Vec3(0, 0, -9.81);
  sim.walls.push_back(Wall{Vec3::Zero(), Vec3::UnitZ(), side * a});
  for (int k = 0; k < side * side; ++k) {
    const double R = R0 * (1 + 0.01 * sym(rng));
    const Vec3 x((k % side + 0.5) * a, (k / side + 0.5) * a, R * (1 - 0.005 - 0.01 * u01(rng)));  // 0.5 - 1.5 % in
    sim.particles.add(x, R, 2500 * 4.0 / 3.0 * pi * R * R * R, 0.1 * Vec3(sym(rng), sym(rng), 0.1 * sym(rng)),
                      20 * Vec3(sym(rng), sym(rng), sym(rng)));
  }
  sim.skin = 0.5e-3;
  for (int k = 0; k < 30; ++k) sim.step();  // under half of t_c = 100 steps: few have bounced off
  BOOST_REQUIRE_GT(sim.particles.size(), 8192u);  // over the wall loop's threshold
  BOOST_REQUIRE_GT(sim.wall_contact_count(), 9000u);
  return positions_and_spins(sim);
}
BOOST_AUTO_TEST_CASE(wall_rows_split_bitwise_same_for_one_and_two_threads) {
  const auto one = layer_run(1), two = layer_run(2);
  std::size_t differ = 0;
  for (std::size_t k = 0; k < one.size(); ++k) differ += one[k] != two[k];
  BOOST_CHECK_EQUAL(differ, 0u);
}

// Scene::contact_forces off stores a pair's force only for the slots whose partner gathers it
// (other blocks' columns, two threads here): the same sums, so the same bits as with it on.
BOOST_AUTO_TEST_CASE(contact_forces_off_changes_nothing) {
  const auto& kept = threaded_run<Viscoelastic>(1);
  for (int threads : {1, 2}) {
    const auto& lean = threaded_run<Viscoelastic, Forceless>(threads);
    std::size_t differ = 0;
    for (std::size_t k = 0; k < kept.size(); ++k) differ += kept[k] != lean[k];
    BOOST_TEST_INFO("threads " << threads);
    BOOST_CHECK_EQUAL(differ, 0u);
  }
}
