// The dense scenes end to end, small: deposition (every grain kept, none out of the box,
// overlaps bounded, the bed file read back exactly) and the impact on the bed it wrote
// (energy conserved to the ledger's round-off; the models' path ledgers agree with the
// integrator's account to its O(dt^2) error).
#define BOOST_TEST_MODULE scenes
#include <boost/test/unit_test.hpp>

#include <filesystem>
#include <fstream>

#include "cases/deposition/deposition.hpp"
#include "cases/impact/impact.hpp"
#include "models/pournin.hpp"
#include "models/viscoelastic.hpp"
#include "models/walton.hpp"

using namespace dem;

namespace {
deposition::Config small_bed() {
  deposition::Config c;
  c.grains = 600;
  c.width = 0.012;  // 12 mean diameters: 9 x 9 grains per lattice layer
  c.max_time = 0.5;
  return c;
}
std::filesystem::path scratch(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / ("dem_test_scenes_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return dir / name;
}
}  // namespace

template <class Model, bool Periodic>
deposition::Result deposit(const deposition::Config& c) {
  auto r = deposition::run<Model, Periodic>(c, NoHook{}, [](long, double, double) {});
  BOOST_TEST_MESSAGE(Model::name << (Periodic ? " periodic" : " walled") << ": settled " << r.settled << " at "
                                 << r.settling_time << " s, packing fraction " << r.packing_fraction
                                 << ", coordination " << r.coordination_bulk << ", max overlap "
                                 << r.max_overlap_ratio << " R (static estimate " << r.static_overlap_ratio << " R)");
  BOOST_CHECK_EQUAL(r.grains_kept, std::size_t(c.grains));
  BOOST_CHECK_EQUAL(r.bed.grains.size(), std::size_t(c.grains));
  BOOST_CHECK_EQUAL(r.outside_box, 0u);
  // The bound: a settled bed carries its weight on contacts of the loading stiffness; the
  // largest contact force in a packing is a few times the mean (force chains: an exponential
  // tail, its largest of ~2000 contacts ~ ln(2000) ~ 8 times the mean), and the paper's model
  // can rest on its softer final branch (slope alpha k1, alpha = 0.5 here). So the largest
  // overlap stays below 8 / alpha = 16 times the static estimate, and far below the 1% of a
  // radius that soft-sphere codes aim at.
  BOOST_CHECK_LT(r.max_overlap_ratio, 16 * r.static_overlap_ratio);
  BOOST_CHECK_LT(r.max_overlap_ratio, 0.01);
  for (const auto& g : r.bed.grains) {
    BOOST_CHECK(g.x.z() > 0);
    if (!Periodic) BOOST_CHECK(g.x.x() > 0 && g.x.x() < c.width && g.x.y() > 0 && g.x.y() < c.width);
  }
  return r;
}

BOOST_AUTO_TEST_CASE(deposition_keeps_its_grains_in_the_box) {
  const auto r = deposit<Viscoelastic, false>(small_bed());  // four side walls
  BOOST_CHECK(r.settled);
}

BOOST_AUTO_TEST_CASE(deposition_packs_and_the_bed_file_round_trips) {
  deposition::Config c = small_bed();
  c.grains = 1000;
  c.width = 0.008;     // periodic 8 x 8 diameters, 14 diameters deep: a bulk slab 4 from each end
  c.settle_ke = 1e-4;  // a tenth of a grain's m g d per grain still moving
  const auto r = deposit<Walton, true>(c);
  BOOST_CHECK(r.settled);
  // A random packing of frictional spheres (mu = 0.5) of similar size: solid fraction 0.55 - 0.64
  // (random loose to random close) and 4 - 6 contacts per grain in the bulk.
  BOOST_CHECK(r.packing_fraction > 0.55 && r.packing_fraction < 0.64);
  BOOST_CHECK(r.coordination_bulk > 4.0 && r.coordination_bulk < 6.0);
  const auto file = scratch("bed.data");
  write_bed(file, r.bed, "test bed");
  const Bed b = read_bed(file);
  BOOST_REQUIRE_EQUAL(b.grains.size(), r.bed.grains.size());
  for (std::size_t k = 0; k < b.grains.size(); ++k) {
    BOOST_CHECK_EQUAL(b.grains[k].id, r.bed.grains[k].id);
    BOOST_CHECK((b.grains[k].x - r.bed.grains[k].x).norm() == 0.0);  // 17 digits: exact
    BOOST_CHECK((b.grains[k].v - r.bed.grains[k].v).norm() == 0.0);
    BOOST_CHECK_EQUAL(b.grains[k].diameter, r.bed.grains[k].diameter);
  }
  for (int a = 0; a < 2; ++a) BOOST_CHECK_EQUAL(b.box.hi[a], r.bed.box.hi[a]);
}

// One bed for both impacts (each model first relaxes it with its own contact histories).
std::filesystem::path impact_bed() {
  static const std::filesystem::path file = [] {
    const auto f = scratch("impact_bed.data");
    write_bed(f, deposit<Viscoelastic, true>(small_bed()).bed, "test bed");
    return f;
  }();
  return file;
}

template <class Model>
void impact_on_a_small_bed() {
  const auto file = impact_bed();
  impact::Config c;
  c.bed = file.string();
  c.diameter = 3e-3;
  c.drop_height = 0.02;
  c.relax = 1e-3;
  c.max_time = 0.01;
  c.settle = 2e-3;
  const auto r = impact::run<Model>(c, NoHook{}, [](long, double, double = 0) {});
  BOOST_TEST_MESSAGE(Model::name << " impact: depth " << r.final_depth << " m, dissipated " << r.dissipated
                                 << " J (paths " << r.path_dissipated << " J) of " << r.impact_energy + r.potential_lost
                                 << " J, stored at the end " << r.stored << " J, balance error " << r.energy_balance_error
                                 << "; paths - dissipated: " << (r.path_dissipated - r.dissipated) / (r.impact_energy + r.potential_lost)
                                 << " of the energy released");
  // Round-off: the ledger books each contact's exact share of every kick; summed over ~1e4
  // steps and ~2e3 contacts, 1e-16 relative per term stays below 1e-11 of the impact energy.
  BOOST_CHECK_LT(std::abs(r.energy_balance_error), 1e-11);
  BOOST_CHECK_GT(r.final_depth, 0.0);
  BOOST_CHECK_GT(r.max_projectile_contacts, 0u);
  // The models' own accounts follow each contact's force-overlap path; the integrator's differs
  // from it by its energy error, which the column bounds by (pi dt / t_c)^2 = 4e-3 of the work
  // brought at dt = t_c/50 (tests/test_column.cpp); the work brought here is about the energy
  // released, so 1e-2 of it leaves a margin of 2.5.
  const double released = r.impact_energy + r.potential_lost;
  BOOST_CHECK_LT(std::abs(r.path_dissipated - r.dissipated), 1e-2 * released);
  // The paper's model is second order and its error here far smaller: 4.8e-5 of the energy
  // released (printed); we allow 2e-4, which still sees the energy held at the end (1.5e-3 of
  // it) counted as dissipated. (The viscoelastic model is first order: 1.6e-3 observed.)
  if constexpr (std::is_same_v<Model, Pournin>) BOOST_CHECK_LT(std::abs(r.path_dissipated - r.dissipated), 2e-4 * released);
  BOOST_CHECK_GT(r.dissipated, 0.5 * released);
}

BOOST_AUTO_TEST_CASE(impact_conserves_energy_viscoelastic) { impact_on_a_small_bed<Viscoelastic>(); }
BOOST_AUTO_TEST_CASE(impact_conserves_energy_pournin) { impact_on_a_small_bed<Pournin>(); }

// The accounts start at the impact. 40 steps after it, the projectile still falling towards the
// bed (it starts a skin above, at 0.044 m/s), the bed's contacts hold the elastic energy they held
// before and dissipate next to nothing: `dissipated` (the work done on the contacts since the
// impact minus the change of what they hold) and `path_dissipated` (the paths' dissipation since
// the impact) must both be next to nothing, not what the contacts held or dissipated before:
// observed 2.6e-3 (viscoelastic) and 1.6e-3 (the paper's model) of what the contacts hold
// (printed); we allow 1e-2 of it.
template <class Model>
void accounts_start_at_the_impact() {
  impact::Config c;
  c.bed = impact_bed().string();
  c.diameter = 3e-3;
  c.drop_height = 1e-4;
  c.relax = 1e-3;
  c.max_time = 40 * c.spec.t_c / 50;  // 40 steps
  c.settle = 1.0;
  const auto r = impact::run<Model>(c, NoHook{}, [](long, double, double = 0) {});
  BOOST_TEST_MESSAGE(Model::name << " 40 steps after the impact: held " << r.stored << " J, dissipated " << r.dissipated
                                 << " J, paths " << r.path_dissipated << " J");
  BOOST_CHECK_GT(r.stored, 0.0);
  BOOST_CHECK_LT(std::abs(r.dissipated), 1e-2 * r.stored);
  BOOST_CHECK_LT(std::abs(r.path_dissipated), 1e-2 * r.stored);
}
BOOST_AUTO_TEST_CASE(accounts_start_at_the_impact_viscoelastic) { accounts_start_at_the_impact<Viscoelastic>(); }
BOOST_AUTO_TEST_CASE(accounts_start_at_the_impact_pournin) { accounts_start_at_the_impact<Pournin>(); }

// --aim-x, --aim-y: the projectile falls onto the middle of the box moved by the aim (the bed is
// periodic sideways, so every aim is a spot of the same bed), and its first position is exactly
// that (it starts a skin above the bed, out of contact, falling straight down). An aim beyond
// half a side is refused, naming the option. The bed is read back to know its box.
BOOST_AUTO_TEST_CASE(impact_falls_where_aimed) {
  impact::Config c;
  c.bed = impact_bed().string();
  c.diameter = 3e-3;
  c.drop_height = 0.01;
  c.relax = 2 * c.spec.t_c / 50;
  c.max_time = 2 * c.spec.t_c / 50;
  c.settle = 1.0;
  const Bed bed = read_bed(c.bed);
  const Vec3 L = bed.box.length(), mid = 0.5 * (bed.box.lo + bed.box.hi);
  c.aim_x = 0.3 * L.x();
  c.aim_y = -0.45 * L.y();
  double x = 0, y = 0;
  bool seen = false;
  auto hook = [&](const auto& sim) {
    const auto& p = sim.particles;
    if (seen || p.size() != bed.grains.size() + 1) return;
    std::size_t k = 0;  // the projectile: the largest sphere
    for (std::size_t q = 1; q < p.size(); ++q) if (p.R[q] > p.R[k]) k = q;
    x = p.x[k].x();
    y = p.x[k].y();
    seen = true;
  };
  impact::run<Viscoelastic>(c, hook, [](long, double, double = 0) {});
  BOOST_REQUIRE(seen);
  BOOST_CHECK_EQUAL(x, mid.x() + c.aim_x);
  BOOST_CHECK_EQUAL(y, mid.y() + c.aim_y);
  for (const char* option : {"--aim-x", "--aim-y"}) {
    impact::Config bad = c;
    if (std::string(option) == "--aim-x") bad.aim_x = 0.51 * L.x(); else bad.aim_y = -0.51 * L.y();
    try {
      impact::run<Viscoelastic>(bad, NoHook{}, [](long, double, double = 0) {});
      BOOST_ERROR(option << " beyond half a side was accepted");
    } catch (const ParameterError& e) {
      BOOST_CHECK_MESSAGE(std::string(e.what()).starts_with(std::string(option) + " = "), e.what());
      BOOST_CHECK_MESSAGE(std::string(e.what()).find("half the bed's side") != std::string::npos, e.what());
    }
  }
}

// A data file as another code writes it (LAMMPS's write_data lists atoms in any order, with
// image flags and comments): every grain read back by id with its own velocity and spin, and
// the particles get radius d/2 and mass rho pi d^3 / 6 (atom_style sphere). Values checked
// exactly: they are decimal literals read by the same parser and one product each.
BOOST_AUTO_TEST_CASE(bed_file_in_any_order) {
  const auto file = scratch("any_order.data");
  {
    std::ofstream f(file);
    f << "LAMMPS data file via write_data\n\n3 atoms\n1 atom types\n\n"
         "0 0.01 xlo xhi\n-0.002 0.003 ylo yhi\n0 0.02 zlo zhi\n\n"
         "Atoms # sphere\n\n"
         "7 1 0.002 2500 0.001 0.002 0.003 0 0 0\n"
         "2 1 0.001 1000 0.004 0.0 0.005 1 0 0\n"
         "5 1 0.003 3000 0.007 0.001 0.009\n\n"
         "Velocities\n\n"
         "5 0.5 0.6 0.7 50 60 70\n"
         "7 0.1 0.2 0.3 10 20 30\n"
         "2 -0.1 -0.2 -0.3 -10 -20 -30\n";
  }
  const Bed b = read_bed(file);
  BOOST_REQUIRE_EQUAL(b.grains.size(), 3u);
  const long ids[3] = {2, 5, 7};
  const double d[3] = {0.001, 0.003, 0.002}, rho[3] = {1000, 3000, 2500};
  const Vec3 v[3] = {Vec3(-0.1, -0.2, -0.3), Vec3(0.5, 0.6, 0.7), Vec3(0.1, 0.2, 0.3)};
  for (int k = 0; k < 3; ++k) {
    BOOST_TEST_INFO("atom " << ids[k]);
    BOOST_CHECK_EQUAL(b.grains[k].id, ids[k]);
    BOOST_CHECK_EQUAL(b.grains[k].diameter, d[k]);
    BOOST_CHECK((b.grains[k].v - v[k]).norm() == 0.0);
    BOOST_CHECK((b.grains[k].w - 100 * v[k]).norm() < 1e-12);
  }
  BOOST_CHECK_EQUAL(b.box.lo[1], -0.002);
  BOOST_CHECK_EQUAL(b.box.hi[2], 0.02);
  Particles p;
  add_bed(p, b);
  BOOST_REQUIRE_EQUAL(p.size(), 3u);
  for (int k = 0; k < 3; ++k) {
    BOOST_TEST_INFO("atom " << ids[k]);
    BOOST_CHECK_EQUAL(p.R[k], 0.5 * d[k]);
    BOOST_CHECK_CLOSE(p.m[k], rho[k] * pi / 6 * d[k] * d[k] * d[k], 1e-12);
    BOOST_CHECK((p.w[k] - b.grains[k].w).norm() == 0.0);
  }
}
