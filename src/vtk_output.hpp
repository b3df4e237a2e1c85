// ParaView output of a running simulation: three streams under DIR, each a .pvd collection
// of .vtu frames (vtk_writer.hpp):
//   particles.pvd  one vertex per grain: id, radius, mass, velocity, angular_velocity, force,
//                  kinetic_energy, coordination, and the scene's own (Scene::particle_fields);
//                  points in memory order, which re-sorting changes; id (Particles::id) does not
//   contacts.pvd   one line per contact, grain centre to grain centre (wall contact: grain
//                  centre to its contact point on the wall), each file standalone; cell data:
//                  particle_i, particle_j (ids), wall, normal, normal_force, normal_overlap,
//                  [tangential_force, tangential_overlap], stored_energy,
//                  dissipated_energy, work_in, work_returned, and the model's own fields
//                  (Model::output: e.g. the branch of the hysteretic laws, legend in the
//                  field data "branch_legend"), and the scene's own (Scene::contact_fields)
//   walls.pvd      one square patch of each infinite wall, sized by Wall::half_size (one frame:
//                  the walls do not move)
// A scene without tangential forces writes no tangential field.
#pragma once

#include <array>
#include <chrono>
#include <filesystem>
#include <memory>
#include <string>

#include "particles.hpp"
#include "vtk_writer.hpp"

namespace dem {

namespace vtk {

// Collects named fields value by value, in the order first seen.
class FieldSet {
 public:
  void add(const std::string& name, double v, bool integer = false) { field(name, 1, integer).values.push_back(v); }
  void add(const std::string& name, const Vec3& v) {
    auto& f = field(name, 3, false);
    f.values.insert(f.values.end(), {v.x(), v.y(), v.z()});
  }
  // Keep the names (an empty frame still carries every array), drop the values.
  void clear_values() { for (auto& f : fields_) f.values.clear(); }
  std::vector<Field> take() { return std::move(fields_); }

 private:
  std::vector<Field> fields_;
  Field& field(const std::string& name, int comps, bool integer) {
    for (auto& f : fields_) if (f.name == name) return f;
    fields_.push_back(Field{name, comps, integer, {}});
    return fields_.back();
  }
};

template <class Sim>
Mesh particle_mesh(const Sim& sim) {
  const Particles& p = sim.particles;
  Mesh m;
  m.kind = CellKind::vertex;
  std::vector<int> coordination(p.size(), 0);
  for (const auto& c : sim.pair_contact_states()) { ++coordination[c.i]; ++coordination[c.j]; }
  for (const auto& c : sim.wall_contacts()) ++coordination[c.i];
  FieldSet f;
  for (std::size_t k = 0; k < p.size(); ++k) {
    m.points.push_back(p.x[k]);
    m.cells.push_back({static_cast<std::int64_t>(k)});
    f.add("id", p.id[k], true);  // the grain's own id: re-sorting moves grains in memory, not their ids
    f.add("radius", p.R[k]);
    f.add("mass", p.m[k]);
    f.add("velocity", p.v[k]);
    double ke = 0.5 * p.m[k] * p.v[k].squaredNorm();
    if constexpr (Sim::rotation) {
      f.add("angular_velocity", p.w[k]);
      ke += 0.5 * p.I[k] * p.w[k].squaredNorm();
    }
    f.add("force", p.f[k]);
    f.add("kinetic_energy", ke);
    f.add("coordination", coordination[k], true);
    using Scene = typename Sim::scene_type;
    if constexpr (requires { Scene::particle_fields(sim, k, [](const char*, double, bool) {}); })
      Scene::particle_fields(sim, k, [&](const char* name, double v, bool integer) { f.add(name, v, integer); });
  }
  m.point_data = f.take();
  return m;
}

template <class Sim>
Mesh contact_mesh(const Sim& sim) {
  using Model = typename Sim::model_type;
  using Record = typename Sim::Record;
  const Particles& p = sim.particles;
  Mesh m;
  m.kind = CellKind::line;
  FieldSet f;
  // The grains by their ids (the particles' "id", the error messages), not by where re-sorting
  // has put them in memory; a wall contact's particle_j is -1.
  auto describe = [&](const Record& c, int wall, double id_i, double id_j) {
    f.add("particle_i", id_i, true);
    f.add("particle_j", id_j, true);
    f.add("wall", wall, true);
    f.add("normal", c.u);
    if constexpr (Sim::keep_forces) f.add("normal_force", c.normal_force);  // (not kept: no field)
    f.add("normal_overlap", c.overlap);
    if constexpr (Sim::tangential) {
      if constexpr (Sim::keep_forces) f.add("tangential_force", c.tangential.force);
      f.add("tangential_overlap", c.tangential.overlap.norm());
    }
    if constexpr (keeps_books<Model>()) {  // scenes that keep the models' ledgers
      Ledger L = c.normal.ledger;
      if constexpr (Sim::tangential) {
        const Ledger& T = c.tangential.state.ledger;
        L.work_in += T.work_in; L.work_returned += T.work_returned; L.stored += T.stored;
      }
      f.add("stored_energy", L.stored);
      f.add("dissipated_energy", L.dissipated());
      f.add("work_in", L.work_in);
      f.add("work_returned", L.work_returned);
    }
    Model::output(c.normal, [&](const char* name, double v, bool integer) { f.add(name, v, integer); });
    if constexpr (Sim::tangential)
      Model::output_tangential(c.tangential.state, [&](const char* name, double v, bool integer) { f.add(name, v, integer); });
    using Scene = typename Sim::scene_type;
    if constexpr (requires { Scene::contact_fields(sim, c, wall >= 0, [](const char*, double, bool) {}); })
      Scene::contact_fields(sim, c, wall >= 0, [&](const char* name, double v, bool integer) { f.add(name, v, integer); });
  };
  describe(Record{}, -1, 0, 0);  // declare every field, even for a frame without contacts
  f.clear_values();
  auto line = [&](const Vec3& a, const Vec3& b) {
    const auto n = static_cast<std::int64_t>(m.points.size());
    m.points.push_back(a);
    m.points.push_back(b);
    m.cells.push_back({n, n + 1});
  };
  for (const auto& c : sim.pair_contact_states()) {
    line(p.x[c.i], sim.partner_position(c));  // across the periodic boundary if need be
    describe(c, -1, p.id[c.i], p.id[c.j]);
  }
  for (const auto& c : sim.wall_contacts()) {
    const Wall& w = sim.walls[c.j];
    line(p.x[c.i], p.x[c.i] - (p.x[c.i] - w.point).dot(w.normal) * w.normal);
    describe(c, static_cast<int>(c.j), p.id[c.i], -1.0);
  }
  m.cell_data = f.take();
  if constexpr (Model::hysteretic) m.field_data.emplace_back("branch_legend", branch_legend);
  return m;
}

template <class Sim>
Mesh wall_mesh(const Sim& sim) {
  Mesh m;
  m.kind = CellKind::polygon;
  FieldSet f;
  for (std::size_t k = 0; k < sim.walls.size(); ++k) {
    const Wall& w = sim.walls[k];
    const Vec3 a = w.normal.unitOrthogonal(), b = w.normal.cross(a);
    const double h = w.half_size;
    const auto n = static_cast<std::int64_t>(m.points.size());
    for (const auto& [s, t] : {std::pair{-1, -1}, std::pair{1, -1}, std::pair{1, 1}, std::pair{-1, 1}})
      m.points.push_back(w.point + h * (s * a + t * b));
    m.cells.push_back({n, n + 1, n + 2, n + 3});
    f.add("wall", double(k), true);
    f.add("normal", w.normal);
  }
  m.cell_data = f.take();
  return m;
}

}  // namespace vtk

// The output hook of the cases: call after every step (and once before the first); writes a
// frame of each stream every `every` steps and times itself. Files are created at the first
// frame, that is once the case has validated its input and started.
class VtkOutput {
 public:
  VtkOutput(std::filesystem::path dir, long every, vtk::Options opt)
      : dir_(std::move(dir)), every_(every), opt_(opt) {}

  template <class Sim>
  void operator()(const Sim& sim) {
    if (every_ <= 0 || sim.steps % every_ != 0 || sim.steps == last_) return;
    last_ = sim.steps;
    const auto t0 = std::chrono::steady_clock::now();
    if (!streams_) streams_ = std::make_unique<Streams>(dir_, opt_);
    streams_->particles.write(sim.time, vtk::particle_mesh(sim));
    streams_->contacts.write(sim.time, vtk::contact_mesh(sim));
    // Walls are fixed: one frame, which ParaView shows at every time.
    if (!sim.walls.empty() && streams_->walls.frames().empty()) streams_->walls.write(sim.time, vtk::wall_mesh(sim));
    seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  double seconds() const { return seconds_; }
  std::size_t frames() const { return streams_ ? streams_->particles.frames().size() : 0; }

  // --- robust runs (issue 10) ---
  using FrameList = std::vector<std::pair<double, std::string>>;
  // The three collections so far (restart files keep them) and where they continue from.
  std::array<FrameList, 3> frame_lists() const {
    if (!streams_) return {};
    return {streams_->particles.frames(), streams_->contacts.frames(), streams_->walls.frames()};
  }
  void resume(const std::array<FrameList, 3>& lists, long last_step) {
    last_ = last_step;
    // A stream continues where it has frames, or where a collection exists (to drop frames
    // written after the checkpoint); streams never written stay unwritten.
    const char* names[3] = {"particles", "contacts", "walls"};
    bool any = false;
    for (int s = 0; s < 3; ++s) any = any || !lists[s].empty() || std::filesystem::exists(dir_ / (std::string(names[s]) + ".pvd"));
    if (!any) return;
    if (!streams_) streams_ = std::make_unique<Streams>(dir_, opt_);
    vtk::Series* series[3] = {&streams_->particles, &streams_->contacts, &streams_->walls};
    for (int s = 0; s < 3; ++s)
      if (!lists[s].empty() || std::filesystem::exists(dir_ / (std::string(names[s]) + ".pvd"))) series[s]->resume(lists[s]);
  }
  // A frame now, whatever --vtk-every says (the last frame of a run that stops or fails).
  template <class Sim>
  void write_now(const Sim& sim) {
    if (sim.steps == last_) return;
    const long every = every_;
    every_ = 1;
    (*this)(sim);
    every_ = every;
  }
  const std::filesystem::path& dir() const { return dir_; }

 private:
  struct Streams {
    vtk::Series particles, contacts, walls;
    Streams(const std::filesystem::path& d, vtk::Options o)
        : particles(d, "particles", o), contacts(d, "contacts", o), walls(d, "walls", o) {}
  };
  std::filesystem::path dir_;
  long every_, last_ = -1;
  vtk::Options opt_;
  std::unique_ptr<Streams> streams_;
  double seconds_ = 0;
};

}  // namespace dem
