// The simulator: owns the particles, walls and contacts, and every loop over them.
//
//   Simulator<Model, Scene, Integrator>
//
// Model: a force law of models/ (Params, NormalState, TangentialState, normal_force,
// tangential_force). Scene: compile-time traits saying what the scene needs (see SceneTraits);
// what it does not need is not compiled in. Integrator: the order in which the simulator's
// kicks, drifts and force evaluations are called (integrator.hpp). No virtual call anywhere:
// one binary per (case, model).
//
// A step, as the integrator composes it, runs these loops, each over all grains or all slots
// and each spread over the OpenMP threads in fixed contiguous blocks:
//   kick, drift        per grain (the drift also finds the largest displacement since the last
//                      neighbour build)
//   build              when a grain has moved more than skin/2: wrap periodic positions,
//                      now and then re-sort the grains along a space-filling curve, new
//                      candidate rows, contact records moved to their new slots (contacts.hpp)
//   near list          after a build, and when a grain has moved more than near_skin/2 since
//                      the last one: the candidate slots within near_skin of touching
//   pair / wall loop   per near slot (pairs) or candidate slot (walls): overlap, then the
//                      model, in place; a slot writes only its own record and exchange
//   gather             per grain: gravity, then its row's slots, its column's, its walls', in
//                      that order
// Nothing is summed across threads, so every result is bitwise the same for any number of
// threads (tests/test_threads.cpp, tests/test_dense.cpp).
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "../models/common.hpp"
#include "contacts.hpp"
#include "integrator.hpp"
#include "kinematics.hpp"
#include "neighbours.hpp"
#include "particles.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

// How many slots ahead the slot loop prefetches each partner's grain data (README, "Prefetch").
#ifndef DEM_PREFETCH
#define DEM_PREFETCH 16
#endif

// The per-row and per-grain loop bodies are inlined into their loop (GCC 12 leaves them as a
// call per row or grain, each reloading its captures: about 70 instructions a row), and that
// loop is compiled once, as a function both the one-thread and the threaded path call. Two
// inlined copies were once optimised apart (a*b + c contracted to an FMA in one, not in the
// other); with contraction off they round alike, and one copy still guards bit-for-bit
// equality across thread counts against whatever else a compiler may do to two copies.
#if defined(__GNUC__)
#define DEM_INLINED __attribute__((always_inline))
#define DEM_ONE_COPY __attribute__((noinline))
#else
#define DEM_INLINED
#define DEM_ONE_COPY
#endif

namespace dem {

// Where block t of T contiguous blocks of [0, n) begins: every threaded loop splits its work with
// this one formula, so a scatter plan built on the blocks matches the loop that uses them.
template <class I>
constexpr I block_begin(I n, long t, long T) {
  return n * static_cast<I>(t) / static_cast<I>(T);
}

// body(k) for k in [0, n), over the OpenMP threads in contiguous blocks when n is large enough
// to pay for it (entering a parallel region, even a disabled one, costs microseconds).
// Thread t of T takes [block_begin(n, t, T), block_begin(n, t + 1, T)).
template <class Body>
inline void for_each_index(long n, long threshold, Body&& body) {
  auto range = [&](long first, long last) DEM_ONE_COPY {
    std::remove_cvref_t<Body> b = body;  // a local copy: its captures can stay in registers
    for (long k = first; k < last; ++k) b(k);
  };
#ifdef _OPENMP
  if (n > threshold) {
#pragma omp parallel
    {
      const long t = omp_get_thread_num(), T = omp_get_num_threads();
      range(block_begin(n, t, T), block_begin(n, t + 1, T));
    }
    return;
  }
#else
  (void)threshold;
#endif
  range(0, n);
}

// The largest of the values body(k) returns, for k in [0, n) (>= 0), threaded like
// for_each_index (max is exact: any order gives the same bits).
template <class Body>
inline double max_over_index(long n, long threshold, Body&& body) {
  auto range = [&](long first, long last) DEM_ONE_COPY {
    std::remove_cvref_t<Body> b = body;  // as in for_each_index
    double worst = 0.0;
    for (long k = first; k < last; ++k) worst = std::max(worst, b(k));
    return worst;
  };
#ifdef _OPENMP
  if (n > threshold) {
    double w = 0;
#pragma omp parallel reduction(max : w)
    {
      const long t = omp_get_thread_num(), T = omp_get_num_threads();
      w = range(block_begin(n, t, T), block_begin(n, t + 1, T));
    }
    return w;
  }
#else
  (void)threshold;
#endif
  return range(0, n);
}

// The hook of a case that observes nothing.
struct NoHook {
  template <class Sim>
  void operator()(const Sim&) const {}
};

// What a scene may ask for. Derive and override.
struct SceneTraits {
  static constexpr bool rotation = true;       // spins and torques
  static constexpr bool tangential = true;     // tangential forces and springs (Eqs. 3, 6, 8)
  static constexpr bool gravity = false;
  static constexpr bool walls = false;
  static constexpr bool energy_ledger = false; // exact discrete work per contact (see below)
  static constexpr bool contact_bookkeeping = true;  // the models' ledgers and counters per contact
  // Each contact's force, kept for observers (pair_contacts, VTK output). Off: a pair's force is
  // stored only where the partner's gather needs it (as the torque arm always is), 24 bytes a
  // touching slot and step less to write; observers then see pair_contact_states() (no forces)
  // and VTK frames have no force fields.
  static constexpr bool contact_forces = true;
  static constexpr std::array<bool, 3> periodic{false, false, false};  // per axis, Box
  using Neighbours = AllPairs;
};

struct NoTangential {};
struct NoWork {};
struct NoEvents {};

// What a contact keeps from step to step in its slot of the contact table: the models' states,
// the tangential spring, the last normal, and (energy-ledger scenes) the work booked so far.
// Plain data: it can be copied, written to a restart file, or handed to another engine.
template <class Model>
struct TangentialSpring {
  typename Model::TangentialState state{};
  Vec3 overlap = Vec3::Zero();  // xi_t
};
template <class Model, bool Tangential, bool Work, bool Events = false>
struct Slot {
  typename Model::NormalState normal{};
  [[no_unique_address]] std::conditional_t<Tangential, TangentialSpring<Model>, NoTangential> tangential{};
  Vec3 u = Vec3::UnitX();  // u_n at the last evaluation, Eq. (1)
  double m_eff = 0, m_t = 0;  // Eqs. (19)-(20), fixed when the contact opens
  [[no_unique_address]] std::conditional_t<Work, double, NoWork> work{};
  // [event-aware] EventVerlet only: the last forces, the touch fraction, the phase of the contact.
  [[no_unique_address]] std::conditional_t<Events, EventState, NoEvents> event{};
};

template <class Model>
struct TangentialContact {
  typename Model::TangentialState state{};
  Vec3 overlap = Vec3::Zero();  // xi_t
  Vec3 force = Vec3::Zero();    // phi_t (after the Coulomb limit)
};

// One contact as observers see it (output, cases, tests): the slot's state with the geometry
// and forces of the last evaluation. i is a grain; j a grain (id[i] < id[j]) or a wall index,
// both storage indices at the time the record was made.
template <class Model, bool Tangential>
struct Contact {
  std::uint32_t i = 0, j = 0;
  typename Model::NormalState normal{};
  [[no_unique_address]] std::conditional_t<Tangential, TangentialContact<Model>, NoTangential>
      tangential{};
  Vec3 u = Vec3::UnitX();      // u_n at the last evaluation, Eq. (1)
  Vec3 force = Vec3::Zero();   // f = f_{G1->G2}, Eq. (7): the force on j
  double overlap = 0;          // xi_n
  double normal_force = 0;     // phi_n
  double m_eff = 0;
  double work = 0;             // energy ledger: work done on the contact by the grains
  std::uint8_t image = no_image;  // periodic image of j seen from i
  std::uint64_t key() const { return (std::uint64_t(i) << 32) | j; }
};

// The variant of a model a scene asks for: with or without its bookkeeping.
template <class M, bool Books>
struct model_variant { using type = M; };
template <class M, bool Books>
  requires requires { typename M::template variant<Books>; }
struct model_variant<M, Books> { using type = typename M::template variant<Books>; };

// A run that cannot go on (non-finite state, grains through each other): distinct from bad
// input, so that a case can exit with its own status after writing what it can (issue 10).
struct RunFailure : std::runtime_error {
  using std::runtime_error::runtime_error;
};

template <class ModelArg, class Scene, class Integrator = VelocityVerlet>
class Simulator {
 public:
  // Scene::contact_bookkeeping (default on): the models' per-contact ledgers and counters.
  using Model = typename model_variant<ModelArg, Scene::contact_bookkeeping>::type;
  using model_type = Model;
  using scene_type = Scene;
  using Params = typename Model::Params;
  using Neighbours = typename Scene::Neighbours;
  static constexpr bool rotation = Scene::rotation;
  static constexpr bool tangential = Scene::tangential;
  static constexpr bool ledger = Scene::energy_ledger;
  static constexpr bool needs_rate = Model::needs_rate;
  static constexpr std::array<bool, 3> periodic = Scene::periodic;
  static constexpr bool any_periodic = periodic[0] || periodic[1] || periodic[2];
  // [event-aware] the integrator asks for the touch/release treatment (integrator.hpp)
  static constexpr bool events = event_aware<Integrator>();
  static constexpr bool keep_forces = Scene::contact_forces || Scene::energy_ledger;  // book_kick reads them
  using Record = Contact<Model, tangential>;
  using SlotState = Slot<Model, tangential, ledger, events>;

  Particles particles;
  std::vector<Wall> walls;
  Vec3 gravity = Vec3::Zero();
  Params params;       // grain-grain contacts
  Params wall_params;  // grain-wall contacts (by default the same)
  Box box;             // periodic axes: the period
  double skin = -1;    // neighbour skin (m); < 0: 0.2 of the mean radius, fixed at the first step
  long resort_every = 0;  // re-sort the grains in memory every this many builds (0: never)
  double dt = 0, time = 0;
  long steps = 0;

  Simulator(const Params& p, double time_step) : params(p), wall_params(p), dt(time_step) {}

  // One time step; the integrator decides the order of kicks, drifts and forces.
  void step() {
    if (steps == 0 || restart_) {  // forces at t = 0; nothing has moved yet, so no spring increment
      prepare();
      spring_dt_ = 0.0;
      compute_forces();
      restart_ = false;
    }
    spring_dt_ = dt;
    Integrator::step(*this);
    time += dt;
    ++steps;
  }

  // After grains were added or moved by hand between steps: the next step starts as the first
  // one does (forces at the current positions, lists rebuilt; contact histories are kept).
  // Required: the near list (build_near) knows how far grains went only from their speeds.
  void restart() { restart_ = true; }
  // The energy ledger from now on: contact and gravity work start again from zero.
  void reset_energy_ledger() {
    closed_work_ = gravity_work_ = 0.0;
    if constexpr (ledger)
      for (auto* t : {&pairs_, &walls_})
        for (auto& c : t->rec) c.work = 0.0;
  }

  // The contacts as records (i, j filled in), in slot order: grain by grain, partners
  // ascending. Built on demand (output, observers); the loops never need them.
  const std::vector<Record>& pair_contacts() const {
    static_assert(keep_forces, "pair_contacts() needs Scene::contact_forces; pair_contact_states() has all but the forces");
    return view<false>(pair_view_, pair_view_ok_);
  }
  // The same records in any scene; without Scene::contact_forces their forces are zero.
  const std::vector<Record>& pair_contact_states() const { return view<false>(pair_view_, pair_view_ok_); }
  const std::vector<Record>& wall_contacts() const { return view<true>(wall_view_, wall_view_ok_); }
  std::size_t pair_contact_count() const { return count_active(pairs_); }
  std::size_t wall_contact_count() const { return count_active(walls_); }
  // Contacts that ended during the last step, as they were when they ended: the overlap went
  // back to zero and the law was brought there (its ledger is complete).
  const std::vector<Record>& closed_pairs() const { return closed_pairs_; }
  const std::vector<Record>& closed_wall_contacts() const { return closed_walls_; }
  // Candidate slots of the neighbour list, and how many builds so far.
  std::size_t pair_slots() const { return pairs_.slots(); }
  std::size_t wall_slots() const { return walls_.slots(); }
  long neighbour_builds() const { return builds_; }
  // The near list (build_near): its slots now, and how many times it was made.
  std::size_t near_slots() const { return near_slot_.size(); }
  long near_builds() const { return near_builds_; }
  // Where grain `id` is stored now (grains move in memory when re-sorted).
  std::size_t index_of(std::uint32_t id) const {
    if (where_.size() != particles.size()) {
      where_.assign(particles.size(), 0);
      for (std::size_t k = 0; k < particles.size(); ++k) where_[particles.id[k]] = static_cast<std::uint32_t>(k);
    }
    return where_[id];
  }
  // The centre of j as seen from i (across the periodic boundary if the contact is).
  Vec3 partner_position(const Record& c) const {
    Vec3 x = particles.x[c.j];
    if constexpr (any_periodic) x += image_shift(c.image, box.length());
    return x;
  }
  // The deepest overlap of two grains in contact now, over the smaller radius: a pass over the
  // slots, for scenes that watch how soft their contacts are (the slot loop itself stops a run
  // beyond deepest_overlap).
  double largest_overlap_ratio() const {
    const Particles& p = particles;
    double worst = 0.0;
    for (std::uint32_t i = 0; i < pairs_.grains(); ++i)
      for (std::uint32_t e = pairs_.rows.row[i]; e < pairs_.rows.row[i + 1]; ++e)
        if (pairs_.on[e]) {
          const std::uint32_t j = pairs_.rows.other[e];
          worst = std::max(worst, pair_overlap(i, e) / std::min(p.R[i], p.R[j]));
        }
    return worst;
  }
  // Memory the contact table holds, per slot: record, exchange, three indices (partner, column
  // slot, near slot), three bytes (in contact, scattered directly, kept by the near list) and
  // the periodic image.
  static constexpr std::size_t bytes_per_slot() {
    return sizeof(SlotState) + sizeof(Exchange) + sizeof(std::uint32_t) * 3 + 3 + (any_periodic ? 1 : 0);
  }

  // False once a position or velocity is no longer finite. Cases check it now and then and
  // stop with an error: never NaN silently.
  bool finite() const {
    for (std::size_t k = 0; k < particles.size(); ++k)
      if (!particles.x[k].allFinite() || !particles.v[k].allFinite() || !particles.w[k].allFinite())
        return false;
    return true;
  }
  void require_finite() const {
    if (!finite()) fail(nonfinite_diagnosis());
  }
  // The scene's stiffest mode (integrator.hpp, "Scenes"): the largest grain load (Gershgorin
  // row sum, in units of one contact's omega^2) over the contacts open now, and the time step
  // that bound allows. One pass over the slots, on demand (the cases look every ~100 steps).
  // A hysteretic law on a branch steeper than the one its critical_time_step assumes (the
  // paper's 2a near its knee: Model::stiffness_excess) weighs its contact by that excess.
  struct SceneBound {
    double load = 0, allowed_dt = std::numeric_limits<double>::infinity();
    double stiffness_excess = 1;  // the largest over the contacts (1: none steeper)
    std::uint32_t grain = 0;
  };
  SceneBound scene_bound() const {
    const Particles& p = particles;
    const std::size_t n = p.size();
    std::vector<double> load(n, 0.0);
    SceneBound b;
    auto excess = [&](const SlotState& s, const Params& prm) {
      double x = 1.0;
      if constexpr (requires { Model::stiffness_excess(prm, s.normal, s.m_eff); })
        x = std::max(1.0, Model::stiffness_excess(prm, s.normal, s.m_eff));
      b.stiffness_excess = std::max(b.stiffness_excess, x);
      return x;
    };
    const Table& P = pairs_;
    for (std::size_t i = 0; i + 1 < P.rows.row.size() && i < n; ++i)
      for (std::uint32_t e = P.rows.row[i]; e < P.rows.row[i + 1]; ++e)
        if (P.on[e]) {
          const std::uint32_t j = P.rows.other[e];
          const double x = excess(P.rec[e], params);
          load[i] += x * load_share(p.m[i], p.m[j]);
          load[j] += x * load_share(p.m[j], p.m[i]);
        }
    // A wall law of its own: its contacts weigh by its omega^2 relative to the grains' law.
    const double c1 = Model::critical_time_step(params, tangential), cw = Model::critical_time_step(wall_params, tangential);
    const double wall_weight = (c1 / cw) * (c1 / cw);
    const Table& W = walls_;
    for (std::size_t i = 0; i + 1 < W.rows.row.size() && i < n; ++i)
      for (std::uint32_t e = W.rows.row[i]; e < W.rows.row[i + 1]; ++e)
        if (W.on[e]) load[i] += excess(W.rec[e], wall_params) * wall_weight;
    for (std::size_t i = 0; i < n; ++i)
      if (load[i] > b.load) { b.load = load[i]; b.grain = p.id[i]; }
    if (b.load > 0) b.allowed_dt = scene_fraction * Model::critical_time_step(params, tangential, b.load);
    return b;
  }
  // Stops the run (RunFailure, with the case's last frame) when dt exceeds what the bound
  // allows; returns the bound for the case's report.
  SceneBound require_stable_scene() const {
    const SceneBound b = scene_bound();
    if (dt > b.allowed_dt)
      fail("at step " + std::to_string(steps) + ", t = " + fmt(time) + " s grain " + std::to_string(b.grain) +
           " carries a contact load of " + fmt(b.load) + " (README, Stability): --dt = " + fmt(dt) +
           " s is above the " + fmt(b.allowed_dt) + " s that half the stability limit of its stiffest mode allows "
           "(a shorter --dt, or a longer --t-c)");
    return b;
  }

  // --- robust runs (issue 10): failure hook, diagnosis, restart state ----------------------
  // Called just before a failure is thrown, with the simulator still alive (a case's hook
  // writes a last frame and the state there).
  std::function<void()> on_failure;
  [[noreturn]] void fail(const std::string& what) const {
    if (on_failure) on_failure();
    throw RunFailure(what);
  }
  // The first grain whose position, velocity or spin is not finite, and its contacts.
  std::string nonfinite_diagnosis() const {
    const Particles& p = particles;
    for (std::size_t k = 0; k < p.size(); ++k) {
      const char* what = !p.x[k].allFinite() ? "position" : !p.v[k].allFinite() ? "velocity"
                         : !p.w[k].allFinite() ? "spin" : nullptr;
      if (!what) continue;
      std::string s = "the simulation became non-finite at step " + std::to_string(steps) + ", t = " + fmt(time) +
                      " s: " + what + " of grain " + std::to_string(p.id[k]);
      for (const Record& c : pair_contact_states())
        if (c.i == k || c.j == k) {
          s += "; contact with grain " + std::to_string(p.id[c.i == k ? c.j : c.i]) + ", " + branch_of(c);
          break;
        }
      for (const Record& c : wall_contacts())
        if (c.i == k) { s += "; contact with wall " + std::to_string(c.j) + ", " + branch_of(c); break; }
      return s;
    }
    return "the simulation became non-finite at step " + std::to_string(steps) + ", t = " + fmt(time) + " s";
  }
  // The model's branch of a contact (hysteretic laws), for diagnoses.
  static std::string branch_of(const Record& c) {
    std::string s = "model " + std::string(Model::name);
    Model::output(c.normal, [&](const char* name, double v, bool) {
      if (std::string(name) == "branch") s += " branch " + std::to_string(static_cast<int>(v));
    });
    return s;
  }
  // Every member that the next step reads, named, for restart files: ar(name, member) is
  // called on each (the same list saves and loads, so neither can forget one). What is not
  // here is rebuilt: the scatter plan, the near list, the record views, the scratch sums.
  template <class Archive>
  void visit_state(Archive& ar) {
    Particles& p = particles;
    near_ok_ = false;  // made anew at the next step (after a save too: it changes no result)
    ar("particles/x", p.x); ar("particles/v", p.v); ar("particles/w", p.w);
    ar("particles/f", p.f); ar("particles/t", p.t);
    ar("particles/R", p.R); ar("particles/m", p.m); ar("particles/I", p.I);
    ar("particles/inv_m", p.inv_m); ar("particles/inv_I", p.inv_I); ar("particles/id", p.id);
    ar("particles/v_old", p.v_mean); ar("particles/w_old", p.w_mean);  // the keys of older files
    ar("particles/v_rate", p.v_rate); ar("particles/w_rate", p.w_rate);
    ar("particles/x_build", p.x_build);
    ar("walls", walls);
    ar("sim/gravity", gravity); ar("sim/params", params); ar("sim/wall_params", wall_params);
    ar("sim/box", box); ar("sim/skin", skin); ar("sim/resort_every", resort_every);
    ar("sim/dt", dt); ar("sim/time", time); ar("sim/steps", steps);
    ar("sim/closed_work", closed_work_); ar("sim/gravity_work", gravity_work_);
    ar("sim/spring_dt", spring_dt_); ar("sim/builds", builds_);
    ar("sim/restart_pending", restart_);
    for (auto [name, t] : {std::pair{"pairs", &pairs_}, std::pair{"wall_contacts", &walls_}}) {
      const std::string g = std::string(name) + "/";
      ar(g + "row", t->rows.row); ar(g + "other", t->rows.other); ar(g + "image", t->rows.image);
      ar(g + "records", t->rec); ar(g + "on", t->on); ar(g + "exchange", t->out);
      ar(g + "col", t->col); ar(g + "col_slot", t->col_slot);
    }
    if constexpr (Archive::loading) {  // derived data: rebuilt at the next step
      moved_bound_ = std::numeric_limits<double>::infinity();  // measured at the next step
      plan_ok_ = false;
      plan_threads_ = 0;
      where_.clear();
      pair_view_ok_ = wall_view_ok_ = false;
      closed_pairs_.clear();
      closed_walls_.clear();
      check_loaded();
    }
  }
  // A loaded state must be self-consistent before a loop indexes with it (a file that passed
  // its checksum was written by us, but be strict: no out-of-bounds read on any input).
  void check_loaded() const {
    const std::size_t n = particles.size();
    const Particles& p = particles;
    auto bad = [](const std::string& what) { throw std::invalid_argument("inconsistent state: " + what); };
    for (const auto* a : {&p.v, &p.w, &p.f, &p.t, &p.x_build})
      if (a->size() != n) bad("grain arrays of different lengths");
    for (const auto* a : {&p.R, &p.m, &p.I, &p.inv_m, &p.inv_I})
      if (a->size() != n) bad("grain arrays of different lengths");
    if (p.id.size() != n) bad("grain ids");
    for (const auto* a : {&p.v_mean, &p.w_mean, &p.v_rate, &p.w_rate})
      if (!a->empty() && a->size() != n) bad("grain arrays of different lengths");
    std::vector<char> seen(n, 0);
    for (std::uint32_t i : p.id) { if (i >= n || seen[i]) bad("grain ids"); seen[i] = 1; }
    for (int w = 0; w < 2; ++w) {
      const Table& T = w ? walls_ : pairs_;
      const std::size_t partners = w ? walls.size() : n;
      if (w && T.rows.row.size() == 1 && T.rows.other.empty() && T.rec.empty()) continue;  // never built
      if (T.rows.row.size() != n + 1 || T.rows.row[0] != 0) bad("contact rows");
      for (std::size_t k = 0; k < n; ++k) if (T.rows.row[k + 1] < T.rows.row[k]) bad("contact rows");
      const std::size_t s = T.rows.row[n];
      if (T.rows.other.size() != s || T.rec.size() != s || T.on.size() != s || T.out.size() != s) bad("contact slots");
      if (!T.rows.image.empty() && T.rows.image.size() != s) bad("contact images");
      for (std::uint8_t im : T.rows.image) if (im >= 27) bad("contact images");
      for (std::uint32_t j : T.rows.other) if (j >= partners) bad("contact partners");
      if (!w) {
        if (T.col.size() != n + 1 || T.col_slot.size() != s || T.col[n] != s) bad("contact columns");
        for (std::size_t k = 0; k < n; ++k) if (T.col[k + 1] < T.col[k]) bad("contact columns");
        for (std::uint32_t e : T.col_slot) if (e >= s) bad("contact columns");
      }
    }
  }
  // --- end of robust runs -------------------------------------------------------------------

  double kinetic_energy() const {
    double e = 0;
    for (std::size_t k = 0; k < particles.size(); ++k) {
      e += 0.5 * particles.m[k] * particles.v[k].squaredNorm();
      if constexpr (rotation) e += 0.5 * particles.I[k] * particles.w[k].squaredNorm();
    }
    return e;
  }
  // Energy ledger (Scene::energy_ledger): work the integrator actually transferred from the
  // grains to the contacts, and work done by gravity. Exactly, up to round-off:
  //   KE(t) - KE(0) = gravity_work() - contact_work()
  double contact_work() const {
    double w = closed_work_;
    if constexpr (ledger)
      for (const auto* t : {&pairs_, &walls_})
        for (std::size_t e = 0; e < t->slots(); ++e)
          if (t->on[e]) w += t->rec[e].work;
    return w;
  }
  double gravity_work() const { return gravity_work_; }

  // --- primitives the integrator composes -------------------------------------------------
  // v += h F/m (and spins). With the ledger on, the work of each contact force over this kick
  // is booked: KE changes by m (v_after - v_before).(v_after + v_before)/2 = h F.(v_before +
  // v_after)/2, and F is a sum over contacts, so each contact's share h f.v_c is exact.
  void kick(double h) {
    Particles& p = particles;
    for_each_index(static_cast<long>(p.size()), parallel_grains, [&](long k) {
      // The values held, not read back after their store (kick_drift says why).
      const Vec3 v0 = p.v[k], v1 = mul_add(h * p.inv_m[k], p.f[k], v0);
      p.v[k] = v1;
      if constexpr (ledger) p.v_mean[k] = 0.5 * (v1 + v0);  // what book_kick reads
      if constexpr (rotation) {
        const Vec3 w0 = p.w[k], w1 = mul_add(h * p.inv_I[k], p.t[k], w0);
        p.w[k] = w1;
        if constexpr (ledger) p.w_mean[k] = 0.5 * (w1 + w0);
      }
    });
    if constexpr (ledger) book_kick(h);
  }
  // x += h v; also the largest speed, which bounds how far grains move.
  void drift(double h) {
    Particles& p = particles;
    const long n = static_cast<long>(p.size());
    const double speed2 = max_over_index(n, parallel_grains, [&](long k) {
      p.x[k] = mul_add(h, p.v[k], p.x[k]);
      return norm2(p.v[k]);
    });
    drifted(h, speed2);
  }
  // What a drift by h found: the largest squared speed. The bounds on how far any grain has
  // moved since the neighbour build and since the near list grow by h times that speed.
  void drifted(double h, double speed2) {
    speed_ = std::sqrt(speed2);
    moved_bound_ += std::abs(h) * speed_;
    near_moved_ += std::abs(h) * speed_;
  }
  // Velocity at the time the next forces act, for velocity-dependent forces: v + h F/m with
  // last step's F. After the first half kick this is v(t) + dt a(t) = v(t+dt) + O(dt^2), so a
  // dashpot sees a second-order velocity (the half-step velocity would only be first order).
  void predict_rates(double h) {
    if constexpr (needs_rate) {
      Particles& p = particles;
      for_each_index(static_cast<long>(p.size()), parallel_grains, [&](long k) {
        p.v_rate[k] = mul_add(h * p.inv_m[k], p.f[k], p.v[k]);
        if constexpr (rotation) p.w_rate[k] = mul_add(h * p.inv_I[k], p.t[k], p.w[k]);
      });
    }
  }
  void compute_forces() { compute_forces_then_kick(0.0); }

  // Fused primitives: the same arithmetic in fewer passes over the grains' arrays (which do
  // not fit in cache on a dense scene). kick_drift(h) is kick(h/2), drift(h),
  // predict_rates(h/2); compute_forces_then_kick(h) is compute_forces(), kick(h). With the
  // energy ledger on they are just that sequence (the ledger books each kick).
  void kick_drift(double h) {
    if constexpr (ledger) {
      kick(0.5 * h);
      drift(h);
      predict_rates(0.5 * h);
    } else {
      Particles& p = particles;
      const long n = static_cast<long>(p.size());
      const double hk = 0.5 * h;
      // The arrays' addresses in locals: read through the references, GCC 12 reloaded each
      // address from its vector at every grain (Eigen stores 3-vectors through SSE types,
      // which may alias anything).
      Vec3 *const x = p.x.data(), *const v = p.v.data(), *const w = p.w.data();
      Vec3 *const vr = p.v_rate.data(), *const wr = p.w_rate.data();
      const Vec3 *const f = p.f.data(), *const t = p.t.data();
      const double *const inv_m = p.inv_m.data(), *const inv_I = p.inv_I.data();
      // On several threads, the grains by a cut between two threads' blocks have their
      // position and velocities read by the other core in the slot loop; each store here then
      // waits for that core to give its copy of the line up (100 - 400 ns on these hosts).
      // Prefetching the lines for writing, own_ahead grains ahead, overlaps those waits: the
      // pass took half the time on two threads when the wait was long (README, "Two threads").
      const long own_until = threads_sharing(n) ? n - own_ahead : 0;
      // Each value is loaded once and kept: a reload after a store (any store may alias)
      // waited on the store's forwarding, a chain through memory at every grain.
      auto body = [=](long k) DEM_INLINED {
        if (k < own_until) {
          __builtin_prefetch(x + k + own_ahead, 1);
          __builtin_prefetch(v + k + own_ahead, 1);
          if constexpr (rotation) __builtin_prefetch(w + k + own_ahead, 1);
          if constexpr (needs_rate) __builtin_prefetch(vr + k + own_ahead, 1);
          if constexpr (needs_rate && rotation) __builtin_prefetch(wr + k + own_ahead, 1);
        }
        const double a = hk * inv_m[k];
        const Vec3 fk = f[k];
        const Vec3 vk = mul_add(a, fk, v[k]);
        v[k] = vk;
        x[k] = mul_add(h, vk, x[k]);
        if constexpr (needs_rate) vr[k] = mul_add(a, fk, vk);
        if constexpr (rotation) {
          const double b = hk * inv_I[k];
          const Vec3 tk = t[k];
          const Vec3 wk = mul_add(b, tk, w[k]);
          w[k] = wk;
          if constexpr (needs_rate) wr[k] = mul_add(b, tk, wk);
        }
        return norm2(vk);
      };
      drifted(h, max_over_index(n, parallel_grains, body));
    }
  }
  void compute_forces_then_kick(double h) {
    closed_pairs_.clear();
    closed_walls_.clear();
    pair_view_ok_ = wall_view_ok_ = false;
    if (needs_build()) build();
    if (needs_near_build()) build_near();
    evaluate_slots<false>(pairs_, closed_pairs_);
    if constexpr (Scene::walls) evaluate_slots<true>(walls_, closed_walls_);
    if constexpr (ledger) {
      gather(0.0);
      if (h != 0.0) kick(h);
    } else {
      gather(h);
    }
  }

 private:
  // Below these sizes a loop runs on one thread: a parallel region's fork and barrier cost a
  // few microseconds on idle cores, far more when the cores are shared (threads then wait for
  // each other), and a loop over 8192 grains or slots takes 0.1 - 0.5 ms.
  static constexpr long parallel_grains = 8192, parallel_slots = 8192;
  // How far ahead kick_drift prefetches for writing, in grains (a line's wait, 100 - 400 ns,
  // over a few ns a grain); and whether a pass over n grains runs on several threads.
  static constexpr long own_ahead = 64;
  static bool threads_sharing(long n) {
#ifdef _OPENMP
    return n > parallel_grains && omp_get_max_threads() > 1;
#else
    (void)n;
    return false;
#endif
  }
  static constexpr std::uint32_t prefetch_ahead = DEM_PREFETCH;
  // Slot records larger than this (the paper's model: 176 bytes, 208 when measured; Walton's
  // 144) are prefetched too: with the near list's gaps in the stream, that gained the paper's
  // model 1.12 - 1.15 at 80k and 320k, and Walton 1.06 - 1.09 there once the near list got
  // thinner (2.5 of 3.9 slots per grain); the viscoelastic records (80 bytes) lose 0 - 2 % with
  // it (README, "Prefetch").
  static constexpr std::size_t prefetch_record_above = 128;
  // A record's lines are prefetched at its start and every 64 bytes on; with records on 16-byte
  // boundaries that reaches its last byte only if it lies within 15 bytes of the last prefetch
  // (144 and 208 bytes do; the paper's lean record, 176, does not on half its slots).
  static constexpr bool prefetch_record_end = (sizeof(SlotState) - 1) % 64 >= 16;
  // A quarter of the 3-vectors (24 bytes) straddle two cache lines, and a prefetch brings one.
  // Once the partners' data outgrow the caches, the second line and the radius are worth
  // prefetches of their own: 1.06 - 1.12 (viscoelastic), 1.06 - 1.11 (Walton), 1.14 - 1.21 (the
  // paper's model) at 320k; at 20k their cost is the larger (0.95 - 0.99), at 80k about even
  // (README, "Prefetch"). The bound is in bytes of the partner arrays the loop reads.
  static constexpr std::size_t prefetch_both_lines_above = std::size_t(16) << 20;
  static constexpr std::size_t partner_bytes_per_grain =
      sizeof(Vec3) * (2                             // x, v
                      + rotation                    // w
                      + needs_rate                  // vr: the predicted v
                      + (needs_rate && rotation)    // wr: the predicted w
                      + 1                           // col_force
                      + (rotation && tangential))   // col_arm
      + sizeof(double);                             // R

  using Table = ContactTable<SlotState>;
  Table pairs_, walls_;
  std::vector<Vec3> own_force_, own_arm_;  // per grain: the sums over its own row
  // Column sums without a gather (see scatter_plan): per grain, +f and the arm of the slots
  // whose partner it is, added by the thread of the lowest row block holding such a slot;
  // the slots of other blocks pass through the exchange and are added after, in slot order.
  std::vector<Vec3> col_force_, col_arm_;
  std::vector<std::uint8_t> direct_;                  // per slot: scattered by its thread
  std::vector<std::uint32_t> mixed_start_, mixed_slot_;  // per grain: its exchange slots
  std::vector<std::size_t> pair_block_;  // rows of each thread's block (balance_pair_blocks)
  int plan_threads_ = 0;
  bool plan_ok_ = false;  // false after every build
  std::vector<Record> closed_pairs_, closed_walls_;
  std::vector<std::vector<Record>> closed_parts_;
  typename CellGrid::Grid grid_;
  mutable std::vector<Record> pair_view_, wall_view_;
  mutable bool pair_view_ok_ = false, wall_view_ok_ = false;
  mutable std::vector<std::uint32_t> where_;
  double closed_work_ = 0, gravity_work_ = 0;
  double spring_dt_ = 0;  // time over which springs move in this evaluation (0 at t = 0)
  // A bound on how far any grain has moved since the last build: the displacement last
  // measured plus h times the largest speed of each drift since (needs_build).
  double moved_bound_ = 0;
  // The near list (build_near): per grain, its row's slots within near_skin_ of touching, in
  // slot order; a bound on how far any grain has moved since it was made.
  std::vector<std::uint32_t> near_start_, near_slot_;
  std::vector<std::uint8_t> near_keep_;  // per slot, while the list is made
  double near_moved_ = 0;
  double near_skin_ = 0;  // the skin of the list as made (choose_near_skin)
  double speed_ = 0;      // the largest speed of the last drift
  bool near_ok_ = false;
  long near_builds_ = 0;
  long builds_ = 0;
  bool restart_ = false;

  void prepare() {
    Particles& p = particles;
    const std::size_t n = p.size();
    if constexpr (ledger) { p.v_mean.resize(n); p.w_mean.resize(n); }
    if constexpr (needs_rate) { p.v_rate = p.v; p.w_rate = p.w; }
    if (skin < 0) {
      double mean = 0;
      for (double r : p.R) mean += r;
      skin = n ? 0.2 * mean / n : 0.0;
    }
    require(std::isfinite(skin) && skin >= 0, "skin", skin, "skin >= 0 (m)");
    for (int a = 0; a < 3; ++a)
      if (periodic[a] && !(box.hi[a] > box.lo[a]))
        throw std::invalid_argument(std::string("periodic axis ") + "xyz"[a] + " needs a box with hi > lo");
    p.x_build = p.x;
    builds_ = 0;
  }

  // A rebuild once some grain has moved more than skin / 2 since the last one (Verlet). The
  // displacements are measured (a pass over the positions and those of the build) only when
  // the bound from the speeds says one might be that large; the measurement then restarts
  // the bound. So the rebuilds come at exactly the steps a measurement at every step would
  // give, and a drift reads no positions of the build (at 20k grains that read held a third
  // of the drift's samples).
  bool needs_build() {
    if (builds_ == 0) return true;
    if (!Neighbours::rebuilds && !Scene::walls) return false;
    if (2.0 * moved_bound_ < bound_margin * skin) return false;
    const Particles& p = particles;
    const double moved2 = max_over_index(static_cast<long>(p.size()), parallel_grains,
                                         [&](long k) DEM_INLINED { return (p.x[k] - p.x_build[k]).squaredNorm(); });
    moved_bound_ = std::sqrt(moved2);
    return 4.0 * moved2 > skin * skin;  // moved more than skin / 2
  }
  // The bound triggers a measurement a little early, so that its round-off cannot delay one.
  static constexpr double bound_margin = 0.999;

  // The near list: a second Verlet list inside the candidate rows, with a smaller skin. A
  // candidate slot farther than near_skin from touching when the list is made cannot touch
  // before some grain has moved near_skin/2 (Verlet's argument again), so the pair loop skips
  // it until the list is made again. In a settled bed 42 % of the candidate slots do not touch;
  // the loop no longer loads their partners nor tests them, and its overlap branch, which no
  // predictor could learn, is now nearly always taken. Which slots it visits changes nothing
  // else: a skipped slot adds nothing, the others are visited in the same order, so results
  // are bitwise those of the whole rows, however often the list is made (a restart makes it
  // anew). Skin 0 (lists rebuilt every step): every candidate slot, no criterion.
  //   How far a grain has moved since the list was made is bounded by the sum over the drifts
  // of h times the largest speed (the drift finds it in the pass it makes anyway): no
  // positions to keep and read, which at 80k grains cost 3 - 4 % of a step; the bound is
  // looser than the true displacement, so the list is made somewhat more often.
  //   Its skin is chosen anew each time, from the largest speed of the last drift, so that at
  // that speed the list lasts near_life steps: a thinner list visits fewer slots, but is made
  // more often (a pass over the candidates). On the settled benchmark bed (largest speed
  // about 3 cm/s) fixed skins of 0.03, 0.06, 0.12, 0.25 and 0.5 of the row skin (lists
  // lasting about 25, 50, 100, 200 and 500 steps) ran at 1.03 - 1.11 (a noisy round), 1.04 -
  // 1.05, 1.00 - 1.02, 1 and 0.96 - 0.98 the rate of 0.25 (README, Architecture). Between
  // near_floor (grains at rest) and near_cap (fast grains: 1 m/s at dt = 2 us gives the cap,
  // a list every ~6 steps).
  static constexpr double near_life = 40, near_floor = 0.03, near_cap = 0.25;
  static constexpr double near_margin = 0.9;  // of the near skin: for the round-off of the distances
  double choose_near_skin() const {
    const double s = 2.0 * near_life * std::abs(dt) * speed_ / near_margin;
    return std::clamp(s, near_floor * skin, near_cap * skin);
  }
  // The shift of each of the 27 periodic images (particles.hpp, image_shift), for table lookups.
  std::array<Vec3, 27> image_shifts() const {
    std::array<Vec3, 27> shift;
    for (std::uint8_t k = 0; k < 27; ++k) shift[k] = image_shift(k, box.length());
    return shift;
  }
  bool needs_near_build() const {
    if (!near_ok_) return true;
    const double s = near_margin * near_skin_;
    return s > 0.0 && 2.0 * near_moved_ > s;
  }
  // Threaded in two passes over the rows (which slots, then where they go), so that the
  // list is the same for any number of threads.
  void build_near() {
    const Particles& p = particles;
    const long n = static_cast<long>(pairs_.grains());
    const std::array<Vec3, 27> shift = image_shifts();
    const double s_in = near_skin_ = choose_near_skin();
    const std::uint32_t* row = pairs_.rows.row.data();
    const std::uint32_t* other = pairs_.rows.other.data();
    const std::uint8_t* image = pairs_.rows.image.data();
    const std::uint8_t* on = pairs_.on.data();
    near_keep_.resize(pairs_.slots());
    near_start_.assign(n + 1, 0);
    std::uint8_t* keep = near_keep_.data();
    std::uint32_t* start = near_start_.data();
    const Vec3 *const x = p.x.data(), *const sh = shift.data();
    const double* const R = p.R.data();
    for_each_index(n, parallel_grains, [=](long i) DEM_INLINED {
      std::uint32_t count = 0;
      for (std::uint32_t e = row[i]; e < row[i + 1]; ++e) {
        const std::uint32_t j = other[e];
        Vec3 d = x[j] - x[i];
        if constexpr (any_periodic) d += sh[image[e]];
        const double reach = R[i] + R[j] + s_in;
        // A contact stays listed whatever its distance (the loop must see it close). Skin 0:
        // every slot, though the touching ones would do (rows are then rebuilt whenever
        // anything moves), so that a skin-0 reference (test_dense) bypasses this test.
        keep[e] = s_in <= 0.0 || norm2(d) < reach * reach || on[e];
        count += keep[e];
      }
      start[i + 1] = count;
    });
    for (long i = 0; i < n; ++i) start[i + 1] += start[i];
    near_slot_.resize(start[n]);
    std::uint32_t* slot = near_slot_.data();
    for_each_index(n, parallel_grains, [=](long i) DEM_INLINED {
      std::uint32_t k = start[i];
      for (std::uint32_t e = row[i]; e < row[i + 1]; ++e)
        if (keep[e]) slot[k++] = e;
    });
    near_moved_ = 0;
    near_ok_ = true;
    ++near_builds_;
  }

  void build() {
    Particles& p = particles;
    plan_ok_ = false;  // new rows: a new scatter plan
    near_ok_ = false;  // and a new near list
    if constexpr (any_periodic) {  // back into the box: a grain at hi comes back at lo
      const Vec3 L = box.length();
      for (std::size_t k = 0; k < p.size(); ++k)
        for (int a = 0; a < 3; ++a)
          if (periodic[a]) {
            const double s = std::floor((p.x[k][a] - box.lo[a]) / L[a]);
            if (s != 0.0) p.x[k][a] -= s * L[a];
          }
    }
    const NeighbourQuery q{p, box, periodic, skin};
    if constexpr (std::is_same_v<Neighbours, CellGrid>) {
      if (resort_every > 0 && builds_ % resort_every == 0) {
        CellGrid::lay(q, grid_);
        const std::vector<std::uint32_t> order = CellGrid::space_filling_order(q, grid_);
        p.permute(order);
        pairs_.renumber(order, true);
        walls_.renumber(order, false);
        where_.clear();
      }
    }
    Candidates next;
    if constexpr (std::is_same_v<Neighbours, CellGrid>) Neighbours::build(q, next, grid_);
    else Neighbours::build(q, next);
    // A contact whose pair is no longer a candidate (cannot happen under Verlet's criterion,
    // but a scene may move grains by hand): close it where it is.
    pairs_.adopt(std::move(next), true, [&](SlotState s, std::uint32_t i, std::uint32_t j) {
      closed_work_ += close<false>(s, i, j, closed_pairs_);
    });
    if constexpr (Scene::walls) {
      Candidates w;
      detail::build_rows(p.size(), false, w, [&](std::size_t k, auto&& add) {
        for (std::uint32_t s = 0; s < walls.size(); ++s)
          if ((p.x[k] - walls[s].point).dot(walls[s].normal) < p.R[k] + skin) add(s, no_image);
      });
      walls_.adopt(std::move(w), false, [&](SlotState s, std::uint32_t i, std::uint32_t j) {
        closed_work_ += close<true>(s, i, j, closed_walls_);
      });
    }
    p.x_build = p.x;
    moved_bound_ = 0;
    ++builds_;
  }

  // Velocity of the grains used for the rates (dxi/dt) of velocity-dependent models.
  const Vec3& vr(std::size_t k) const {
    if constexpr (needs_rate) return particles.v_rate[k]; else return particles.v[k];
  }
  Vec3 wr(std::size_t k) const {
    if constexpr (needs_rate && rotation) return particles.w_rate[k]; else return Vec3::Zero();
  }
  Vec3 spin(std::size_t k) const {
    if constexpr (rotation) return particles.w[k]; else return Vec3::Zero();
  }
  double r2_over_I(std::size_t k) const {
    if constexpr (rotation) return particles.R[k] * particles.R[k] * particles.inv_I[k]; else return 0.0;
  }

  // The grains' arrays as raw pointers, taken once per loop: held in registers, they are not
  // reloaded after every store (Eigen's vector stores may alias anything, a std::vector's own
  // pointer included).
  struct Hot {
    const Vec3 *x, *v, *w, *vr, *wr;
    const double *R, *m, *inv_m, *inv_I;
  };
  Hot hot() const {
    const Particles& p = particles;
    return {p.x.data(), p.v.data(), rotation ? p.w.data() : nullptr,
            needs_rate ? p.v_rate.data() : p.v.data(), needs_rate && rotation ? p.w_rate.data() : nullptr,
            p.R.data(), p.m.data(), p.inv_m.data(), p.inv_I.data()};
  }

  // Eq. (2): velocity of grain b relative to grain i at the contact point, normal n, from the
  // velocities and spins given (those of the drift, or the predicted ones); for a wall
  // (grain 1, at rest) only grain b's.
  template <bool Wall>
  DEM_HOT static Vec3 relative_velocity(const Vec3* v, const Vec3* w, const double* R, std::size_t i,
                                        std::size_t b, const Vec3& n) {
    Vec3 vc = v[b], arm = Vec3::Zero();
    if constexpr (rotation) arm = R[b] * w[b];
    if constexpr (!Wall) {
      vc -= v[i];
      if constexpr (rotation) arm = mul_add(R[i], w[i], arm);
    }
    if constexpr (rotation) vc = cross_add(n, arm, vc);
    return vc;
  }

  // The heart of the contact loop, shared by grain-grain and grain-wall contacts: given u_n
  // and xi_n, evaluate the model on the slot's state and return f, the force on grain j
  // (Eq. 7). Grain 1 of the paper is i, grain 2 is j; for a wall, grain 1 is the wall (at
  // rest, no radius) and grain 2 is i.
  template <bool Wall>
  DEM_HOT Vec3 evaluate(const Hot& p, const Params& prm, SlotState& c, const Vec3& u, double xi_n,
                        std::size_t i, std::size_t j) const {
    const std::size_t b = Wall ? i : j;  // grain 2
    NormalGeometry ng{xi_n, 0.0, c.m_eff};
    if constexpr (needs_rate) {
      Vec3 dv = p.vr[b];
      if constexpr (!Wall) dv -= p.vr[i];
      ng.rate = -dot(dv, u);  // Eq. (5)
    }
    const double phi = Model::normal_force(prm, c.normal, ng);
    Vec3 f = phi * u;
    if constexpr (tangential) {
      // Eq. (2) at mid-step, with the velocities the drift used. The mid-step normal is left
      // unnormalised: its length is 1 - O(angle^2), a third-order term here.
      const Vec3 u_mid = 0.5 * (c.u + u);
      const Vec3 vc = relative_velocity<Wall>(p.v, p.w, p.R, i, b, u_mid);
      double sdt = spring_dt_;
      if constexpr (events)  // [event-aware] the first sample's spring moves over the time in contact
        if (c.event.phase == EventState::touched) sdt *= double(c.event.s);
      const TransportedSpring s = transport_spring(c.tangential.overlap, c.u, u, vc, sdt);
      TangentialGeometry tg{s.overlap, s.increment, Vec3::Zero(), c.m_t};
      if constexpr (needs_rate)  // Eq. (6), with the predicted velocities
        tg.rate = -tangential_part(relative_velocity<Wall>(p.vr, p.wr, p.R, i, b, u), u);
      f += Model::tangential_force(prm, c.tangential.state, tg, phi);
      c.tangential.overlap = tg.overlap;
    }
    c.u = u;
    return f;
  }

  // A contact whose overlap is gone: bring the normal law to zero overlap (so its path and
  // ledger end at the origin), drop what the tangential spring still held, and hand the
  // record to `closed`. Returns the work it had booked (energy ledger).
  template <bool Wall>
  double close(SlotState& c, std::uint32_t i, std::uint32_t j, std::vector<Record>& closed) const {
    end_law<Wall>(c, i, j);
    return retire(c, i, j, closed);
  }
  template <bool Wall>
  void end_law(SlotState& c, std::uint32_t i, std::uint32_t j) const {
    const double rate = Wall ? -dot(vr(i), c.u) : -dot(vr(j) - vr(i), c.u);  // dxi_n/dt
    Model::normal_force(Wall ? wall_params : params, c.normal, NormalGeometry{0.0, rate, c.m_eff});
    if constexpr (keeps_books<Model>()) {
      c.normal.ledger.stored = 0.0;
      if constexpr (tangential) c.tangential.state.ledger.stored = 0.0;
    }
  }
  double retire(const SlotState& c, std::uint32_t i, std::uint32_t j, std::vector<Record>& closed) const {
    Record r = record_of(c, i, j);
    r.m_eff = c.m_eff;
    closed.push_back(r);
    return r.work;
  }

  // [event-aware] sigma = t_now - t_event of a touch (inside) or a release (outside) on the free
  // flight of the last drift (integrator.hpp, EventVerlet), for the pair (i, j) or grain i and
  // wall j. The drift's velocities are still in v.
  template <bool Wall>
  double event_lag_of(const Hot& p, std::size_t i, std::uint32_t j, const Vec3& shift) const {
    if constexpr (Wall) {
      const dem::Wall& w = walls[j];
      const double d = dot(p.x[i] - w.point, w.normal), dv = dot(p.v[i], w.normal);
      return event_lag(d * dv, dv * dv, d * d - p.R[i] * p.R[i], dt);
    } else {
      Vec3 d = p.x[j] - p.x[i];
      if constexpr (any_periodic) d += shift;
      const Vec3 dv = p.v[j] - p.v[i];
      const double reach = p.R[i] + p.R[j];
      return event_lag(dot(d, dv), norm2(dv), norm2(d) - reach * reach, dt);
    }
  }
  // [event-aware] the force a sample exchanges (integrator.hpp, EventVerlet): the first
  // sample's weighted, the second's with the touch's slope term, the others as the law gave.
  static Vec3 weigh(SlotState& c, const Vec3& F) {
    EventState& ev = c.event;
    Vec3 out = F;
    if (ev.phase == EventState::touched) {
      out = (0.5 + double(ev.s)) * F;
      ev.df.setZero();
      ev.phase = EventState::second;
    } else {
      ev.df = F - ev.f;
      if (ev.phase == EventState::second) {
        const double s = ev.s;
        out += (0.125 - 0.5 * s * s) * ev.df;
        ev.phase = EventState::inside;
      }
    }
    ev.f = F;
    return out;
  }

  // Pair slot e of row i: its overlap at the present positions (what the slot loop computes,
  // with j's periodic image).
  double pair_overlap(std::uint32_t i, std::uint32_t e) const {
    const Particles& p = particles;
    const std::uint32_t j = pairs_.rows.other[e];
    Vec3 xj = p.x[j];
    if constexpr (any_periodic) xj += image_shift(pairs_.image(e), box.length());
    return p.R[i] + p.R[j] - std::sqrt(norm2(xj - p.x[i]));
  }
  // The record of a slot: its state, plus what the last evaluation gave (force f on j).
  Record record_of(const SlotState& c, std::uint32_t i, std::uint32_t j) const {
    Record r;
    r.i = i;
    r.j = j;
    r.normal = c.normal;
    if constexpr (tangential) {
      r.tangential.state = c.tangential.state;
      r.tangential.overlap = c.tangential.overlap;
    }
    r.u = c.u;
    if constexpr (ledger) r.work = c.work;
    return r;
  }
  template <bool Wall>
  Record record_of(const Table& T, std::uint32_t i, std::uint32_t e) const {
    const Particles& p = particles;
    const std::uint32_t j = T.rows.other[e];
    Record r = record_of(T.rec[e], i, j);
    if constexpr (Wall || keep_forces) r.force = T.out[e].f;  // else zero (check_contact's message does not use it)
    r.normal_force = r.force.dot(r.u);  // the tangential force is normal to u_n
    if constexpr (tangential) r.tangential.force = r.force - r.normal_force * r.u;
    if constexpr (Wall) {  // the same formulas as the slot loop, on the same positions
      r.overlap = p.R[i] - dot(p.x[i] - walls[j].point, walls[j].normal);
    } else {
      if constexpr (any_periodic) r.image = T.image(e);
      r.overlap = pair_overlap(i, e);
    }
    r.m_eff = T.rec[e].m_eff;
    return r;
  }

  // Rows are split into T contiguous blocks, one per thread: the wall rows into nearly equal
  // work (wall_block_begin), the pair rows into nearly equal numbers of slots (the work;
  // grains at the free surface or by the floor have fewer or more partners),
  // [pair_block_[t], pair_block_[t + 1]).
  void balance_pair_blocks(int T) {
    const std::vector<std::uint32_t>& row = pairs_.rows.row;
    const std::size_t n = pairs_.grains(), slots = pairs_.slots();
    pair_block_.assign(T + 1, n);
    pair_block_[0] = 0;
    for (int t = 1; t < T; ++t) {
      const std::size_t goal = slots * t / T;
      const std::size_t r = std::lower_bound(row.begin(), row.begin() + n, goal) - row.begin();
      pair_block_[t] = std::max(pair_block_[t - 1], r);
    }
  }
  // The wall rows' blocks: nearly equal work, a slot counted as wall_slot_rows empty rows. A
  // bed's wall slots are few and bunched (at 20k, 475 of 625 in the first half of the
  // grains), so equal numbers of grains left one thread with twice the other's work; equal
  // numbers of slots would leave one with most of the rows, whose scan is about a third of
  // the loop (from that imbalance, a slot costs about as much as 75 rows). No sum crosses a
  // block.
  static constexpr std::uint64_t wall_slot_rows = 64;
  static std::size_t wall_block_begin(const Table& T, int b, int nt) {
    const std::vector<std::uint32_t>& row = T.rows.row;
    const std::size_t n = T.grains();
    const std::uint64_t goal = (wall_slot_rows * T.slots() + n) * static_cast<std::uint64_t>(b) / nt;
    std::size_t lo = 0, hi = n;  // the first row i with wall_slot_rows * row[i] + i >= goal
    while (lo < hi) {
      const std::size_t mid = lo + (hi - lo) / 2;
      if (wall_slot_rows * row[mid] + mid < goal) lo = mid + 1;
      else hi = mid;
    }
    return lo;
  }
  // Which pair slots scatter their force straight into the partner's column sum. Grain k's
  // column sum is, for any T, the sum from zero of its column slots' forces in ascending slot
  // order. The thread of the lowest block holding one of k's column slots adds those of its
  // own block in order while it runs; slots of higher blocks (there are few: grains are
  // sorted along a space-filling curve, so partners are mostly in the same block) go through
  // the exchange and are added, in order, by the gather. Same additions in the same order:
  // bitwise the same result on any number of threads, and no gather at all on one.
  void scatter_plan(int T) {
    if (T == plan_threads_ && plan_ok_) return;
    plan_threads_ = T;
    plan_ok_ = true;
    const Table& P = pairs_;
    const std::size_t n = P.grains();
    std::vector<int> first_block(n, -1), row_block(n);
    balance_pair_blocks(T);
    for (int t = 0; t < T; ++t)
      for (std::size_t i = pair_block_[t]; i < pair_block_[t + 1]; ++i) row_block[i] = t;
    for (std::size_t i = 0; i < n; ++i)
      for (std::uint32_t e = P.rows.row[i]; e < P.rows.row[i + 1]; ++e) {
        int& b = first_block[P.rows.other[e]];
        if (b < 0) b = row_block[i];  // rows ascend: the first seen is the lowest block
      }
    direct_.assign(P.slots(), 1);
    for (std::size_t i = 0; i < n; ++i)
      for (std::uint32_t e = P.rows.row[i]; e < P.rows.row[i + 1]; ++e)
        direct_[e] = row_block[i] == first_block[P.rows.other[e]];
    mixed_start_.assign(n + 1, 0);
    mixed_slot_.clear();
    for (std::size_t k = 0; k < n; ++k) {
      for (std::uint32_t c = P.col[k]; c < P.col[k + 1]; ++c)
        if (!direct_[P.col_slot[c]]) mixed_slot_.push_back(P.col_slot[c]);
      mixed_start_[k + 1] = static_cast<std::uint32_t>(mixed_slot_.size());
    }
    col_force_.assign(n, Vec3::Zero());
    col_arm_.assign(n, Vec3::Zero());
  }

  // The slot loop, for grain pairs or grain-wall pairs: overlap, evaluate in place, exchange.
  template <bool Wall>
  void evaluate_slots(Table& T, std::vector<Record>& closed) {
    const long n = static_cast<long>(T.grains());
    const std::array<Vec3, 27> shift = image_shifts();  // looked up per slot
    // The first slot (lowest index) where grains go through each other, times 2, plus 1 when
    // it is because the normal turned: a deterministic choice for the error message.
    std::uint64_t bad = std::numeric_limits<std::uint64_t>::max();
    const Hot p = hot();
    const std::uint32_t* row_start = T.rows.row.data();
    const std::uint32_t* other = T.rows.other.data();
    const std::uint8_t* image = T.rows.image.data();
    SlotState* rec = T.rec.data();
    std::uint8_t* on = T.on.data();
    Exchange* out = T.out.data();
#ifdef _OPENMP
    // Wall rows are split once the grains are many, like a grain loop: a bed's wall slots are
    // few (its floor layer), but its rows are all grains, and one thread alone kept the other
    // waiting.
    const bool split = static_cast<long>(T.slots()) > parallel_slots || (Wall && n > parallel_grains);
    const int nt = split ? omp_get_max_threads() : 1;
#else
    const int nt = 1;
#endif
    Vec3* own_force = nullptr;
    Vec3* own_arm_of = nullptr;
    Vec3* col_force = nullptr;
    Vec3* col_arm = nullptr;
    const std::uint8_t* direct = nullptr;
    if constexpr (!Wall) {
      own_force_.resize(n);
      if constexpr (rotation && tangential) own_arm_.resize(n);
      own_force = own_force_.data();
      own_arm_of = own_arm_.data();
      scatter_plan(nt);
      col_force = col_force_.data();
      col_arm = col_arm_.data();
      direct = direct_.data();
    }
    const Params& prm = Wall ? wall_params : params;
    const std::uint32_t* near_start = near_start_.data();
    const std::uint32_t* near_slot = near_slot_.data();
    const std::uint32_t n_visit = static_cast<std::uint32_t>(near_slot_.size());
    auto row = [&](long i, std::vector<Record>& mine, std::uint64_t& worst, auto big) DEM_INLINED {
      Vec3 own_f = Vec3::Zero(), own_arm = Vec3::Zero();
      // The slot's force f (on j) to the two grains: the row's sum, the partner's column.
      auto give = [&](std::uint32_t e, std::uint32_t j, const Vec3& f, const Vec3& u) {
        Vec3 arm = Vec3::Zero();
        if constexpr (rotation && tangential) arm = cross(f, u);  // -u x f
        if constexpr (!Wall) {
          own_f -= f;  // the row's own grain, in row order
          if constexpr (rotation && tangential) own_arm += arm;
          if (direct[e]) {  // the partner's column sum, in slot order (scatter_plan)
            col_force[j] += f;
            if constexpr (rotation && tangential) col_arm[j] += arm;
          }
        }
        // The exchange: what another gather reads (wall slots, exchanged pair slots),
        // and every force when observers or the energy ledger want them.
        const bool exchanged = Wall || !direct[e];
        if (keep_forces || exchanged) out[e].f = f;
        if constexpr (rotation && tangential)
          if (exchanged) out[e].arm = arm;
      };
      // Pairs: the row's near slots (build_near); walls: all of its slots (they are few).
      const std::uint32_t* visit = Wall ? nullptr : near_slot;
      const std::uint32_t k_lo = Wall ? row_start[i] : near_start[i];
      const std::uint32_t k_hi = Wall ? row_start[i + 1] : near_start[i + 1];
      for (std::uint32_t k = k_lo; k < k_hi; ++k) {
        const std::uint32_t e = Wall ? k : visit[k];
        const std::uint32_t j = other[e];
        SlotState& c = rec[e];
        if constexpr (!Wall) {
          if (k + prefetch_ahead < n_visit) {
            const std::uint32_t ea = visit[k + prefetch_ahead], q = other[ea];
            if constexpr (sizeof(SlotState) > prefetch_record_above) {  // README, "Prefetch"
              const char* r = reinterpret_cast<const char*>(rec + ea);
              for (std::size_t b = 0; b < sizeof(SlotState); b += 64) __builtin_prefetch(r + b, 1);
              if constexpr (prefetch_record_end) __builtin_prefetch(r + sizeof(SlotState) - 1, 1);
            }
            __builtin_prefetch(p.x + q);
            __builtin_prefetch(p.v + q);
            if constexpr (rotation) __builtin_prefetch(p.w + q);
            if constexpr (needs_rate) __builtin_prefetch(p.vr + q);
            if constexpr (needs_rate && rotation) __builtin_prefetch(p.wr + q);
            __builtin_prefetch(col_force + q, 1);
            if constexpr (rotation && tangential) __builtin_prefetch(col_arm + q, 1);
            if constexpr (decltype(big)::value) {  // the last byte of each 3-vector: its second line, if it has one
              auto last = [](const Vec3* a) { return reinterpret_cast<const char*>(a) + sizeof(Vec3) - 1; };
              __builtin_prefetch(last(p.x + q));
              __builtin_prefetch(last(p.v + q));
              if constexpr (rotation) __builtin_prefetch(last(p.w + q));
              if constexpr (needs_rate) __builtin_prefetch(last(p.vr + q));
              if constexpr (needs_rate && rotation) __builtin_prefetch(last(p.wr + q));
              __builtin_prefetch(p.R + q);
              __builtin_prefetch(last(col_force + q), 1);
              if constexpr (rotation && tangential) __builtin_prefetch(last(col_arm + q), 1);
            }
          }
        }
        double xi_n, r_min;
        Vec3 u;
        if constexpr (Wall) {
          const dem::Wall& w = walls[j];
          xi_n = p.R[i] - dot(p.x[i] - w.point, w.normal);
          u = w.normal;
          r_min = p.R[i];
        } else {
          Vec3 d = p.x[j] - p.x[i];
          if constexpr (any_periodic) d += shift[image[e]];
          const double reach = p.R[i] + p.R[j], r2 = norm2(d);
          xi_n = 0.0;
          u = d;  // set on every path: GCC 12 warned of a use uninitialised (there is none)
          if (r2 < reach * reach) {
            const double dist = std::sqrt(r2);
            xi_n = reach - dist;
            u /= dist;
          }
          r_min = std::min(p.R[i], p.R[j]);
        }
        if (xi_n > 0.0) {
          if constexpr (events)  // [event-aware] released last sample, touching again: a new contact
            if (on[e] && c.event.phase == EventState::released) {
              retire(c, static_cast<std::uint32_t>(i), j, mine);
              on[e] = 0;
            }
          if (!on[e]) {
            c = SlotState{};
            on[e] = 1;
            c.u = u;
            if constexpr (!Wall) {
              c.m_eff = 1.0 / (p.inv_m[i] + p.inv_m[j]);
              c.m_t = 1.0 / (p.inv_m[i] + p.inv_m[j] + r2_over_I(i) + r2_over_I(j));
            } else {  // a wall is grain 1 of the paper, at rest and of infinite mass
              c.m_eff = p.m[i];
              c.m_t = 1.0 / (p.inv_m[i] + r2_over_I(i));
            }
            if constexpr (events)  // [event-aware] touched inside the last step (none at t = 0)
              if (spring_dt_ > 0.0) {
                c.event.s = static_cast<float>(event_lag_of<Wall>(p, i, j, shift[any_periodic ? image[e] : 0]) / dt);
                c.event.phase = EventState::touched;
              }
          }
          const bool jumped = dot(c.u, u) < std::sqrt(0.5);
          Vec3 f = evaluate<Wall>(p, prm, c, u, xi_n, i, j);
          if constexpr (events) f = weigh(c, f);  // [event-aware]
          give(e, j, f, u);
          if (xi_n > deepest_overlap * r_min || jumped) worst = std::min(worst, 2 * std::uint64_t(e) + jumped);
        } else if (on[e]) {
          if constexpr (events) {  // [event-aware] released inside the last step: correct its last sample
            if (c.event.phase != EventState::released && spring_dt_ > 0.0) {
              const double sigma = event_lag_of<Wall>(p, i, j, shift[any_periodic ? image[e] : 0]);
              const double r = 1.0 - sigma / dt;
              const Vec3 fc = (r - 0.5) * c.event.f + (0.5 * (r * r - 0.25)) * c.event.df;
              end_law<Wall>(c, static_cast<std::uint32_t>(i), j);
              c.event.phase = EventState::released;
              give(e, j, fc, c.u);
              continue;
            }
            if (c.event.phase == EventState::released) retire(c, static_cast<std::uint32_t>(i), j, mine);
            else close<Wall>(c, static_cast<std::uint32_t>(i), j, mine);
          } else {
            close<Wall>(c, static_cast<std::uint32_t>(i), j, mine);
          }
          on[e] = 0;
          out[e] = Exchange{};
        }
      }
      if constexpr (!Wall) {
        own_force[i] = own_f;
        if constexpr (rotation && tangential) own_arm_of[i] = own_arm;
      }
    };
    // One copy of the row loop, called by the threaded and the one-thread path alike. Pairs have
    // two instances, with and without the second lines' prefetches, and the bound picks one per
    // call: a test inside the loop, though never taken, cost 8 % at 20k (why, we did not examine).
    // Walls never prefetch, so they compile one.
    auto rows_as = [&](long lo, long hi, std::vector<Record>& mine, std::uint64_t& worst, auto big) DEM_ONE_COPY {
      for (long i = lo; i < hi; ++i) row(i, mine, worst, big);
    };
    auto rows = [&](long lo, long hi, std::vector<Record>& mine, std::uint64_t& worst) {
      if constexpr (!Wall)
        if (particles.size() * partner_bytes_per_grain > prefetch_both_lines_above)
          return rows_as(lo, hi, mine, worst, std::true_type{});
      rows_as(lo, hi, mine, worst, std::false_type{});
    };
    closed_parts_.resize(std::max<std::size_t>(closed_parts_.size(), nt));
    for (auto& part : closed_parts_) part.clear();
#ifdef _OPENMP
    if (nt > 1) {
#pragma omp parallel num_threads(nt) reduction(min : bad)
      {
        // Our own blocks (pair_block_, block_begin), not the runtime's: scatter_plan relies on them. Block b
        // keeps its closed contacts in closed_parts_[b]; should the runtime give fewer threads
        // than asked, each takes several blocks (a grain's column is still summed by one
        // block at a time, in order).
        const int t = omp_get_thread_num(), T_ = omp_get_num_threads();
        for (int b = t; b < nt; b += T_) {
          const long lo = static_cast<long>(Wall ? wall_block_begin(T, b, nt) : pair_block_[b]);
          const long hi = static_cast<long>(Wall ? wall_block_begin(T, b + 1, nt) : pair_block_[b + 1]);
          rows(lo, hi, closed_parts_[b], bad);
        }
      }
    } else
#endif
    {
      rows(0, n, closed_parts_[0], bad);
    }
    for (auto& part : closed_parts_)  // thread blocks are contiguous and in order: slot order
      for (Record& c : part) {
        closed_work_ += c.work;
        closed.push_back(std::move(c));
      }
    if (bad != std::numeric_limits<std::uint64_t>::max()) {
      const std::uint32_t e = static_cast<std::uint32_t>(bad / 2);
      const auto row_of = std::upper_bound(T.rows.row.begin(), T.rows.row.end(), e) - T.rows.row.begin() - 1;
      check_contact(record_of<Wall>(T, static_cast<std::uint32_t>(row_of), e), Wall, bad % 2 == 1);
    }
  }

  // An overlap beyond deepest_overlap (0.2) of the smaller radius, or a contact normal that turns
  // by more than 45 degrees in one step, means the grains are going through each other (an impact
  // too fast for the stiffness, or a step too long for the motion): Eqs. (1)-(2) then no longer
  // describe two touching spheres, and every result after that would be meaningless. (Soft-sphere
  // overlaps are meant to be a small fraction of the radius; the column's are 1e-4 of it.)
  void check_contact(const Record& c, bool wall, bool jumped) const {
    const auto& id = particles.id;
    fail("at step " + std::to_string(steps + 1) + ", t = " + fmt(time) + " s grain " + std::to_string(id[c.i]) + " and " +
         (wall ? "wall " + std::to_string(c.j) : "grain " + std::to_string(id[c.j])) +
         (jumped ? ": the contact normal turned by more than 45 degrees in one step"
                 : " overlap by " + fmt(c.overlap) + " m, more than " + fmt(100 * deepest_overlap) + " % of the smaller radius") +
         " (" + branch_of(c) + "); the grains go through each other (contact too soft for this impact: shorter --t-c or lower speed)");
  }

  // Newton's third law and the torques of Eq. (17): each grain sums, in a fixed order,
  // gravity, -f of its own row's slots (summed by the slot loop, in row order), +f of its
  // column's (summed from zero in slot order: scatter_plan), +f of its walls'.
  void gather(double kick_h) {
    Particles& p = particles;
    const long n = static_cast<long>(p.size());
    // The arrays' addresses in locals, as in kick_drift.
    const std::uint8_t* const on = pairs_.on.data();
    const Exchange *const out = pairs_.out.data(), *const wall_out = walls_.out.data();
    const std::uint32_t* const wall_row = walls_.rows.row.data();
    const std::uint32_t *const mixed_start = mixed_start_.data(), *const mixed_slot = mixed_slot_.data();
    const Vec3 *const own_force = own_force_.data(), *const own_arm = own_arm_.data();
    Vec3 *const col_force = col_force_.data(), *const col_arm = col_arm_.data();
    Vec3 *const f = p.f.data(), *const t = p.t.data(), *const v = p.v.data(), *const w = p.w.data();
    const double *const m = p.m.data(), *const R = p.R.data(), *const inv_m = p.inv_m.data(), *const inv_I = p.inv_I.data();
    const Vec3 g = gravity;
    for_each_index(n, parallel_grains, [=](long k) DEM_INLINED {
      Vec3 F = Scene::gravity ? Vec3(m[k] * g) : Vec3::Zero();
      F += own_force[k];
      Vec3 arm = Vec3::Zero();
      if constexpr (rotation && tangential) arm = own_arm[k];
      Vec3 cf = col_force[k], ca = Vec3::Zero();
      if constexpr (rotation && tangential) ca = col_arm[k];
      for (std::uint32_t s = mixed_start[k]; s < mixed_start[k + 1]; ++s) {
        const std::uint32_t e = mixed_slot[s];
        if (!on[e]) continue;
        cf += out[e].f;
        if constexpr (rotation && tangential) ca += out[e].arm;
      }
      F += cf;
      col_force[k].setZero();  // ready for the next step's scatter
      if constexpr (rotation && tangential) {
        arm += ca;
        col_arm[k].setZero();
      }
      if constexpr (Scene::walls)
        for (std::uint32_t e = wall_row[k]; e < wall_row[k + 1]; ++e) {
          F += wall_out[e].f;
          if constexpr (rotation && tangential) arm += wall_out[e].arm;
        }
      f[k] = F;
      const Vec3 tk = R[k] * arm;  // the torque (unused without rotation)
      if constexpr (rotation) t[k] = tk;
      if (kick_h != 0.0) {  // as kick(h), fused; from the values held, not reloaded (kick_drift)
        v[k] = mul_add(kick_h * inv_m[k], F, v[k]);
        if constexpr (rotation) w[k] = mul_add(kick_h * inv_I[k], tk, w[k]);
      }
    });
  }

  // Work on each contact over one kick of length h: -h f . v_c(mean velocities), the
  // contact's exact share of the kinetic energy change (see kick(), which leaves the means in
  // v_mean, w_mean). Over the threads by rows: a slot's work is its own row's alone, so the
  // bits do not depend on the thread count. Only the near list's slots can be in contact
  // (build_near keeps every contact), so the pairs go through it while it stands (after a
  // restart it is made at the next force evaluation: then every slot); the partners' means
  // are prefetched as in the slot loop, since this pass waits on them (a third of a
  // one-thread impact step when it read both velocities of every slot, unprefetched).
  void book_kick(double h) {
    const Particles& p = particles;
    const Vec3 *const vm = p.v_mean.data(), *const wm = p.w_mean.data();
    const double* const R = p.R.data();
    auto mean_w = [&](std::size_t k) -> Vec3 {
      if constexpr (rotation) return wm[k]; else return Vec3::Zero();
    };
    const std::uint32_t* const other = pairs_.rows.other.data();
    const std::uint32_t* const row = pairs_.rows.row.data();
    SlotState* const rec = pairs_.rec.data();
    const Exchange* const out = pairs_.out.data();
    const std::uint8_t* const on = pairs_.on.data();
    const bool near = near_ok_ && near_start_.size() == pairs_.grains() + 1;
    const std::uint32_t* const visit = near_slot_.data();
    const std::uint32_t* const start = near ? near_start_.data() : row;
    const std::uint32_t n_visit = near ? static_cast<std::uint32_t>(near_slot_.size())
                                       : static_cast<std::uint32_t>(pairs_.slots());
    for_each_index(static_cast<long>(pairs_.grains()), parallel_grains, [=](long i) DEM_INLINED {
      const Vec3 vi = vm[i], wi = mean_w(i);
      const double Ri = R[i];
      for (std::uint32_t k = start[i]; k < start[i + 1]; ++k) {
        const std::uint32_t e = near ? visit[k] : k;
        if (k + prefetch_ahead < n_visit) {
          const std::uint32_t ea = near ? visit[k + prefetch_ahead] : k + prefetch_ahead;
          const std::uint32_t q = other[ea];
          __builtin_prefetch(vm + q);
          if constexpr (rotation) __builtin_prefetch(wm + q);
          __builtin_prefetch(&rec[ea].work, 1);
          __builtin_prefetch(&rec[ea].u);
          __builtin_prefetch(out + ea);
        }
        if (!on[e]) continue;
        SlotState& c = rec[e];
        const std::uint32_t j = other[e];
        const Vec3 vc = contact_velocity(c.u, vi, vm[j], wi, mean_w(j), Ri, R[j]);
        c.work -= h * out[e].f.dot(vc);
      }
    });
    if constexpr (Scene::walls)
      for_each_index(static_cast<long>(walls_.grains()), parallel_grains, [&](long i) {
        for (std::uint32_t e = walls_.rows.row[i]; e < walls_.rows.row[i + 1]; ++e) {
          SlotState& c = walls_.rec[e];
          if (!walls_.on[e]) continue;
          const Vec3 vc = contact_velocity(c.u, Vec3::Zero(), vm[i], Vec3::Zero(), mean_w(i), 0.0, R[i]);
          c.work -= h * walls_.out[e].f.dot(vc);
        }
      });
    if constexpr (Scene::gravity)
      for (std::size_t k = 0; k < p.size(); ++k)
        gravity_work_ += h * p.m[k] * gravity.dot(vm[k]);
  }

  static std::size_t count_active(const Table& T) {
    std::size_t n = 0;
    for (std::uint8_t o : T.on) n += o;
    return n;
  }
  template <bool Wall>
  const std::vector<Record>& view(std::vector<Record>& v, bool& ok) const {
    if (!ok) {
      const Table& T = Wall ? walls_ : pairs_;
      v.clear();
      for (std::uint32_t i = 0; i < T.grains(); ++i)
        for (std::uint32_t e = T.rows.row[i]; e < T.rows.row[i + 1]; ++e)
          if (T.on[e]) v.push_back(record_of<Wall>(T, i, e));
      ok = true;
    }
    return v;
  }
};

}  // namespace dem
