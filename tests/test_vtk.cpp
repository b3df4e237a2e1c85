// ParaView output (src/vtk_output.hpp, src/vtk_writer.cpp): written with VTK's XML writer,
// read back with VTK's XML reader, compared with what the simulator holds.
#define BOOST_TEST_MODULE vtk
#include <boost/test/unit_test.hpp>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <limits>
#include <thread>

#include "cases/column/column.hpp"
#include "models/pournin.hpp"
#include "models/viscoelastic.hpp"
#include "src/simulator.hpp"
#include "src/vtk_output.hpp"

using namespace dem;
namespace fs = std::filesystem;

namespace {

struct Scene3D : SceneTraits {
  static constexpr bool walls = true;
};
struct Normal1D : SceneTraits {
  static constexpr bool tangential = false, rotation = false;
};

// A little heap of grains on a wall, some in contact, moving and spinning.
template <class Model>
Simulator<Model, Scene3D> little_heap() {
  ContactSpec s;
  s.e_n = 0.9; s.e_t = 0.8; s.t_c = 1e-4; s.mu = 0.4; s.alpha = 0.5; s.alpha_t = 0.4;
  Simulator<Model, Scene3D> sim(Model::Params::calibrate(s), 1e-4 / 200);
  sim.walls.push_back(Wall{Vec3::Zero(), Vec3::UnitZ(), 0.05});
  const double R = 0.005, m = 1e-3;
  sim.particles.add(Vec3(0, 0, R * 0.99), R, m, Vec3(0.01, 0, -0.1), Vec3(0, 3, 0));
  sim.particles.add(Vec3(1.98 * R, 0, R * 0.995), R, m, Vec3(-0.02, 0.01, -0.05));
  sim.particles.add(Vec3(R, 1.7 * R, 1.8 * R), R * 1.2, m * 1.7, Vec3(0, -0.03, -0.2), Vec3(1, 0, 2));
  sim.particles.add(Vec3(0.03, 0.03, 0.02), R, m);  // alone
  for (int k = 0; k < 40; ++k) sim.step();
  return sim;
}

const vtk::Field& field(const vtk::Mesh& m, const std::string& name, bool cell) {
  for (const auto& f : cell ? m.cell_data : m.point_data)
    if (f.name == name) return f;
  BOOST_FAIL("missing array " + name);
  throw;
}

void close3(const vtk::Field& f, std::size_t k, const Vec3& v) {
  BOOST_REQUIRE_EQUAL(f.components, 3);
  for (int c = 0; c < 3; ++c) BOOST_CHECK_EQUAL(f.values[3 * k + c], v[c]);  // binary: exact
}

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("dem_test_vtk_" + name + "_" + std::to_string(getpid()));
  fs::remove_all(d);
  return d;
}

}  // namespace

BOOST_AUTO_TEST_CASE(round_trip_matches_the_simulator) {
  auto sim = little_heap<Pournin>();
  BOOST_REQUIRE(!sim.pair_contacts().empty());
  BOOST_REQUIRE(!sim.wall_contacts().empty());
  for (const vtk::Options opt : {vtk::Options{false, true}, vtk::Options{false, false}, vtk::Options{true, false}}) {
    const fs::path dir = fresh_dir("rt");
    VtkOutput out(dir, 1, opt);
    out(sim);
    const auto& p = sim.particles;

    const vtk::Mesh P = vtk::read_vtu(dir / "particles_000000.vtu");
    BOOST_REQUIRE_EQUAL(P.points.size(), p.size());
    BOOST_REQUIRE_EQUAL(P.cells.size(), p.size());
    const double tol = opt.ascii ? 1e-9 : 0.0;  // ASCII keeps about 10 digits
    for (std::size_t k = 0; k < p.size(); ++k) {
      BOOST_CHECK_LE((P.points[k] - p.x[k]).norm(), tol * p.x[k].norm());
      BOOST_CHECK_EQUAL(P.cells[k].size(), 1u);
      BOOST_CHECK_EQUAL(P.cells[k][0], static_cast<std::int64_t>(k));
      BOOST_CHECK_EQUAL(field(P, "id", false).values[k], double(p.id[k]));
      if (!opt.ascii) {
        BOOST_CHECK_EQUAL(field(P, "radius", false).values[k], p.R[k]);
        BOOST_CHECK_EQUAL(field(P, "mass", false).values[k], p.m[k]);
        close3(field(P, "velocity", false), k, p.v[k]);
        close3(field(P, "angular_velocity", false), k, p.w[k]);
        close3(field(P, "force", false), k, p.f[k]);
        // The writer sums the two terms in two statements: a compiler may contract either form
        // into an FMA (GCC across statements, clang 16 only within one), so the two roundings
        // can differ by an ulp or two; a wrong or missing term is off by far more.
        BOOST_CHECK_CLOSE_FRACTION(field(P, "kinetic_energy", false).values[k],
                                   0.5 * p.m[k] * p.v[k].squaredNorm() + 0.5 * p.I[k] * p.w[k].squaredNorm(),
                                   4 * std::numeric_limits<double>::epsilon());
      }
    }
    BOOST_CHECK(field(P, "id", false).integer);

    const vtk::Mesh C = vtk::read_vtu(dir / "contacts_000000.vtu");
    const auto& pc = sim.pair_contacts();
    const auto& wc = sim.wall_contacts();
    BOOST_REQUIRE_EQUAL(C.cells.size(), pc.size() + wc.size());
    BOOST_CHECK(C.kind == vtk::CellKind::line);
    auto check_contact = [&](std::size_t k, const auto& c, bool wall) {
      BOOST_REQUIRE_EQUAL(C.cells[k].size(), 2u);
      const Vec3 a = C.points[C.cells[k][0]], b = C.points[C.cells[k][1]];
      const Vec3 end = wall ? Vec3(p.x[c.i] - (p.x[c.i] - sim.walls[c.j].point).dot(sim.walls[c.j].normal) * sim.walls[c.j].normal)
                            : Vec3(p.x[c.j]);
      BOOST_CHECK_LE((a - p.x[c.i]).norm(), tol);
      BOOST_CHECK_LE((b - end).norm(), tol);
      BOOST_CHECK_EQUAL(field(C, "particle_i", true).values[k], double(p.id[c.i]));
      BOOST_CHECK_EQUAL(field(C, "particle_j", true).values[k], wall ? -1.0 : double(p.id[c.j]));
      BOOST_CHECK_EQUAL(field(C, "wall", true).values[k], wall ? double(c.j) : -1.0);
      BOOST_CHECK_EQUAL(field(C, "branch", true).values[k], double(int(c.normal.branch)));
      if (opt.ascii) return;
      BOOST_CHECK_EQUAL(field(C, "normal_force", true).values[k], c.normal_force);
      BOOST_CHECK_EQUAL(field(C, "normal_overlap", true).values[k], c.overlap);
      close3(field(C, "normal", true), k, c.u);
      close3(field(C, "tangential_force", true), k, c.tangential.force);
      BOOST_CHECK_EQUAL(field(C, "tangential_overlap", true).values[k], c.tangential.overlap.norm());
      const Ledger &n = c.normal.ledger, &t = c.tangential.state.ledger;
      BOOST_CHECK_EQUAL(field(C, "work_in", true).values[k], n.work_in + t.work_in);
      BOOST_CHECK_EQUAL(field(C, "stored_energy", true).values[k], n.stored + t.stored);
      BOOST_CHECK_CLOSE_FRACTION(field(C, "dissipated_energy", true).values[k], n.dissipated() + t.dissipated(), 1e-12);
      BOOST_CHECK_EQUAL(field(C, "energy_E", true).values[k], c.normal.E);
      BOOST_CHECK_EQUAL(field(C, "gross_work_W", true).values[k], c.normal.W);
      BOOST_CHECK_EQUAL(field(C, "given_back_R", true).values[k], c.normal.R);
    };
    for (std::size_t k = 0; k < pc.size(); ++k) check_contact(k, pc[k], false);
    for (std::size_t k = 0; k < wc.size(); ++k) check_contact(pc.size() + k, wc[k], true);
    BOOST_REQUIRE_EQUAL(C.field_data.size(), 1u);
    BOOST_CHECK_EQUAL(C.field_data[0].first, "branch_legend");
    BOOST_CHECK_EQUAL(C.field_data[0].second, branch_legend);

    const vtk::Mesh W = vtk::read_vtu(dir / "walls_000000.vtu");
    BOOST_REQUIRE_EQUAL(W.cells.size(), 1u);
    BOOST_CHECK_EQUAL(W.cells[0].size(), 4u);
    for (const Vec3& q : W.points) BOOST_CHECK_SMALL(q.z(), 1e-15);  // on the plane
    fs::remove_all(dir);
  }
}

// Dense scenes re-sort the grains in memory along a space-filling curve: the points' order
// changes, a grain's id must not. The output names grains by id (Particles::id), as the error
// messages do, so a grain or a contact can be followed from frame to frame
// (paraview/force_overlap.py) and the grain an error names found in its last frame. Until
// 24 December the output wrote the memory index: in the main job's failed 20 cm impacts the
// message named grains 5693 and 5848, and the last frame gave the same pair ids 4035 and 5889.
struct Sorted : SceneTraits {
  static constexpr bool gravity = true, walls = true;
  static constexpr std::array<bool, 3> periodic{true, true, false};
  using Neighbours = CellGrid;
};
BOOST_AUTO_TEST_CASE(grains_keep_their_ids_when_re_sorted) {
  ContactSpec s;
  s.e_n = 0.9; s.e_t = 0.9; s.t_c = 1e-4; s.mu = 0.5;
  Simulator<Viscoelastic, Sorted> sim(Viscoelastic::Params::calibrate(s), 1e-6);
  const double R = 1e-3, L = 10 * 2 * R;
  sim.box.lo = Vec3(0, 0, 0);
  sim.box.hi = Vec3(L, L, 1.0);
  sim.gravity = Vec3(0, 0, -9.81);
  sim.walls.push_back(Wall{Vec3::Zero(), Vec3::UnitZ(), L});
  sim.skin = 0.2 * R;
  sim.resort_every = 1;  // at every build, the first one included
  // Three layers of 10 x 10 in a lattice of spacing 1.98 R (neighbours overlap by 1 %), added
  // from the top layer down and each row backwards: far from the curve's order.
  const double a = 1.98 * R, m = 2500 * 4.0 / 3.0 * pi * R * R * R;
  for (int k = 299; k >= 0; --k)
    sim.particles.add(Vec3((k % 10 + 0.5) * a, (k / 10 % 10 + 0.5) * a, 0.99 * R + (k / 100) * a), R, m);
  for (int k = 0; k < 5; ++k) sim.step();
  const auto& p = sim.particles;
  std::size_t moved = 0;
  for (std::size_t k = 0; k < p.size(); ++k) moved += p.id[k] != k;
  BOOST_REQUIRE_GT(moved, p.size() / 2);  // the re-sort did move them
  BOOST_REQUIRE(!sim.pair_contacts().empty());
  BOOST_REQUIRE(!sim.wall_contacts().empty());

  const fs::path dir = fresh_dir("sorted");
  VtkOutput out(dir, 1, vtk::Options{});
  out(sim);
  const vtk::Mesh P = vtk::read_vtu(dir / "particles_000000.vtu");
  const auto& id = field(P, "id", false).values;
  BOOST_REQUIRE_EQUAL(id.size(), p.size());
  for (std::size_t k = 0; k < p.size(); ++k) BOOST_CHECK_EQUAL(id[k], double(p.id[k]));
  // Grain g was added (k = 299 - g) at the lattice site of k: its point is there still (the
  // grains have moved by far less than a spacing in 5 microseconds).
  for (std::size_t k = 0; k < p.size(); ++k) {
    const int g = static_cast<int>(id[k]), site = 299 - g;
    const Vec3 x0((site % 10 + 0.5) * a, (site / 10 % 10 + 0.5) * a, 0.99 * R + (site / 100) * a);
    BOOST_CHECK_LT((P.points[k] - x0).norm(), 0.01 * R);
  }
  const vtk::Mesh C = vtk::read_vtu(dir / "contacts_000000.vtu");
  const auto &ci = field(C, "particle_i", true).values, &cj = field(C, "particle_j", true).values;
  const auto& pc = sim.pair_contacts();
  const auto& wc = sim.wall_contacts();
  BOOST_REQUIRE_EQUAL(ci.size(), pc.size() + wc.size());
  for (std::size_t k = 0; k < pc.size(); ++k) {
    BOOST_CHECK_EQUAL(ci[k], double(p.id[pc[k].i]));
    BOOST_CHECK_EQUAL(cj[k], double(p.id[pc[k].j]));
  }
  for (std::size_t k = 0; k < wc.size(); ++k) {
    BOOST_CHECK_EQUAL(ci[pc.size() + k], double(p.id[wc[k].i]));
    BOOST_CHECK_EQUAL(cj[pc.size() + k], -1.0);
  }
  fs::remove_all(dir);
}

// A scene without tangential forces writes no tangential field; a model without branches
// writes no branch; an empty frame still carries every array.
BOOST_AUTO_TEST_CASE(fields_follow_the_scene_and_the_model) {
  Simulator<Viscoelastic, Normal1D> sim(Viscoelastic::Params::calibrate(ContactSpec{}, false), 1e-6);
  sim.particles.add(Vec3::Zero(), 0.01, 1.0);
  sim.particles.add(Vec3(0.5, 0, 0), 0.01, 1.0);  // apart: no contact
  const fs::path dir = fresh_dir("fields");
  VtkOutput out(dir, 1, {});
  out(sim);
  const vtk::Mesh C = vtk::read_vtu(dir / "contacts_000000.vtu");
  BOOST_CHECK_EQUAL(C.cells.size(), 0u);
  std::vector<std::string> names;
  for (const auto& f : C.cell_data) names.push_back(f.name);
  auto has = [&](const char* n) { return std::find(names.begin(), names.end(), n) != names.end(); };
  BOOST_CHECK(has("normal_force") && has("dissipated_energy") && has("work_in"));
  BOOST_CHECK(!has("tangential_force") && !has("tangential_overlap") && !has("branch"));
  BOOST_CHECK(C.field_data.empty());
  const vtk::Mesh P = vtk::read_vtu(dir / "particles_000000.vtu");
  for (const auto& f : P.point_data) BOOST_CHECK(f.name != "angular_velocity");
  BOOST_CHECK(!fs::exists(dir / "walls.pvd"));  // no walls, no stream
  fs::remove_all(dir);
}

// The .pvd is rewritten after each frame through a temporary and a rename: a process killed
// at any moment leaves a collection that parses and lists only complete frames.
BOOST_AUTO_TEST_CASE(killed_run_leaves_a_readable_collection) {
  auto sim = little_heap<Pournin>();
  for (int trial = 0; trial < 3; ++trial) {
    const fs::path dir = fresh_dir("kill" + std::to_string(trial));
    const pid_t child = fork();
    BOOST_REQUIRE(child >= 0);
    if (child == 0) {  // writes frames until killed
      VtkOutput out(dir, 1, {});
      for (long k = 0;; ++k) {
        sim.steps = k;
        out(sim);
      }
    }
    const auto pvd = dir / "contacts.pvd";
    for (int wait = 0; wait < 2000; ++wait) {  // up to 20 s
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
      if (fs::exists(pvd) && vtk::read_pvd(pvd).size() >= std::size_t(5 + 7 * trial)) break;
    }
    kill(child, SIGKILL);
    waitpid(child, nullptr, 0);
    for (const char* stream : {"particles", "contacts", "walls"}) {
      const auto frames = vtk::read_pvd(dir / (std::string(stream) + ".pvd"));
      BOOST_CHECK_GE(frames.size(), 1u);
      for (const auto& [t, file] : frames) {
        const vtk::Mesh m = vtk::read_vtu(dir / file);
        BOOST_CHECK_EQUAL(m.points.size(), std::string(stream) == "walls" ? 4u :
                          std::string(stream) == "particles" ? sim.particles.size() :
                          2 * (sim.pair_contacts().size() + sim.wall_contacts().size()));
      }
    }
    BOOST_CHECK_GE(vtk::read_pvd(dir / "contacts.pvd").size(), std::size_t(5 + 7 * trial));
    fs::remove_all(dir);
  }
}

// A scene adds its own fields: the column numbers beads and contacts as the paper does.
BOOST_AUTO_TEST_CASE(scene_fields) {
  column::ColumnSimulator<Pournin> sim(Pournin::Params::calibrate(ContactSpec{}, false), 1e-7);
  sim.walls.push_back(Wall{});
  const double R = 0.01;
  for (int k = 0; k < 3; ++k) sim.particles.add(Vec3(0, 0, 0.999 * R + k * 1.999 * R), R, 0.1);
  sim.step();
  BOOST_REQUIRE_EQUAL(sim.pair_contacts().size() + sim.wall_contacts().size(), 3u);
  const fs::path dir = fresh_dir("scene");
  VtkOutput out(dir, 1, {});
  out(sim);
  const vtk::Mesh C = vtk::read_vtu(dir / "contacts_000000.vtu");
  const auto& idx = field(C, "contact_index", true).values;
  const auto& wall = field(C, "wall", true).values;
  const auto& j = field(C, "particle_j", true).values;
  for (std::size_t k = 0; k < C.cells.size(); ++k)
    BOOST_CHECK_EQUAL(idx[k], wall[k] >= 0 ? 1.0 : j[k] + 1);  // plate contact 1, then bead k-1/k
  const vtk::Mesh P = vtk::read_vtu(dir / "particles_000000.vtu");
  for (std::size_t k = 0; k < 3; ++k) BOOST_CHECK_EQUAL(field(P, "bead", false).values[k], double(k + 1));
  fs::remove_all(dir);
}

BOOST_AUTO_TEST_CASE(malformed_collection_is_an_error) {
  const fs::path dir = fresh_dir("bad");
  fs::create_directories(dir);
  { std::ofstream(dir / "x.pvd") << "<VTKFile><Collection><DataSet timestep=\"1\" "; }
  BOOST_CHECK_THROW(vtk::read_pvd(dir / "x.pvd"), std::runtime_error);
  BOOST_CHECK_THROW(vtk::read_vtu(dir / "missing.vtu"), std::runtime_error);
  fs::remove_all(dir);
}
