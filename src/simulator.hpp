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
//   pair / wall loop   per candidate slot: overlap, then the model, in place; a slot writes
//                      only its own record and exchange
//   gather             per grain: gravity, then its row's slots, its column's, its walls', in
//                      that order
// Nothing is summed across threads, so every result is bitwise the same for any number of
// threads (tests/test_threads.cpp, tests/test_dense.cpp).
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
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

namespace dem {

// body(k) for k in [0, n), over the OpenMP threads in contiguous blocks when n is large enough
// to pay for it (entering a parallel region, even a disabled one, costs microseconds).
template <class Body>
inline void for_each_index(long n, long threshold, Body&& body) {
  if (n > threshold) {
#pragma omp parallel for schedule(static)
    for (long k = 0; k < n; ++k) body(k);
  } else {
    for (long k = 0; k < n; ++k) body(k);
  }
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
  static constexpr std::array<bool, 3> periodic{false, false, false};  // per axis, Box
  using Neighbours = AllPairs;
};

struct NoTangential {};

template <class Model>
struct TangentialContact {
  typename Model::TangentialState state{};
  Vec3 overlap = Vec3::Zero();  // xi_t
  Vec3 force = Vec3::Zero();    // phi_t (after the Coulomb limit)
};

// One contact, alive while the grains overlap. i is a grain; j a grain (id[i] < id[j]) or a
// wall index, both storage indices at the time the record was last handed out.
// Plain data: it can be copied, written to a restart file, or handed to another engine.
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
  bool active = false;         // the slot holds a contact
  bool jumped = false;         // u_n turned by more than 45 degrees in one step (see check_contact)
  std::uint64_t key() const { return (std::uint64_t(i) << 32) | j; }
};

template <class Model, class Scene, class Integrator = VelocityVerlet>
class Simulator {
 public:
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
  using Record = Contact<Model, tangential>;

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
    if (steps == 0) {  // forces at t = 0; nothing has moved yet, so no spring increment
      prepare();
      spring_dt_ = 0.0;
      compute_forces();
    }
    spring_dt_ = dt;
    Integrator::step(*this);
    time += dt;
    ++steps;
  }

  // The contacts as records (i, j filled in), in slot order: grain by grain, partners
  // ascending. Built on demand (output, observers); the loops never need them.
  const std::vector<Record>& pair_contacts() const { return view(pairs_, pair_view_, pair_view_ok_); }
  const std::vector<Record>& wall_contacts() const { return view(walls_, wall_view_, wall_view_ok_); }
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
  // Memory the contact table holds, per slot (record + exchange + indices).
  static constexpr std::size_t bytes_per_slot() {
    return sizeof(Record) + sizeof(Exchange) + sizeof(std::uint32_t) * 2 + (any_periodic ? 1 : 0);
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
    if (!finite()) throw std::runtime_error("the simulation became non-finite at t = " + fmt(time) + " s");
  }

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
    for (const auto* t : {&pairs_, &walls_})
      for (std::size_t e = 0; e < t->slots(); ++e)
        if (t->rec[e].active) w += t->rec[e].work;
    return w;
  }
  double gravity_work() const { return gravity_work_; }

  // --- primitives the integrator composes -------------------------------------------------
  // v += h F/m (and spins). With the ledger on, the work of each contact force over this kick
  // is booked: KE changes by m (v_after - v_before).(v_after + v_before)/2 = h F.(v_before +
  // v_after)/2, and F is a sum over contacts, so each contact's share h f.v_c is exact.
  void kick(double h) {
    Particles& p = particles;
    if constexpr (ledger) { p.v_old = p.v; if constexpr (rotation) p.w_old = p.w; }
    for_each_index(static_cast<long>(p.size()), parallel_grains, [&](long k) {
      p.v[k] += (h * p.inv_m[k]) * p.f[k];
      if constexpr (rotation) p.w[k] += (h * p.inv_I[k]) * p.t[k];
    });
    if constexpr (ledger) book_kick(h);
  }
  // x += h v; also the largest squared displacement since the last neighbour build.
  void drift(double h) {
    Particles& p = particles;
    const long n = static_cast<long>(p.size());
    double worst = 0;
    auto body = [&](long k) {
      p.x[k] += h * p.v[k];
      return (p.x[k] - p.x_build[k]).squaredNorm();
    };
    if (n > parallel_grains) {
#pragma omp parallel for schedule(static) reduction(max : worst)
      for (long k = 0; k < n; ++k) worst = std::max(worst, body(k));
    } else {
      for (long k = 0; k < n; ++k) worst = std::max(worst, body(k));
    }
    moved2_ = worst;
  }
  // Velocity at the time the next forces act, for velocity-dependent forces: v + h F/m with
  // last step's F. After the first half kick this is v(t) + dt a(t) = v(t+dt) + O(dt^2), so a
  // dashpot sees a second-order velocity (the half-step velocity would only be first order).
  void predict_rates(double h) {
    if constexpr (needs_rate) {
      Particles& p = particles;
      for_each_index(static_cast<long>(p.size()), parallel_grains, [&](long k) {
        p.v_rate[k] = p.v[k] + (h * p.inv_m[k]) * p.f[k];
        if constexpr (rotation) p.w_rate[k] = p.w[k] + (h * p.inv_I[k]) * p.t[k];
      });
    }
  }
  void compute_forces() {
    closed_pairs_.clear();
    closed_walls_.clear();
    pair_view_ok_ = wall_view_ok_ = false;
    if (needs_build()) build();
    evaluate_slots<false>(pairs_, closed_pairs_);
    if constexpr (Scene::walls) evaluate_slots<true>(walls_, closed_walls_);
    gather();
  }

 private:
  // Below these sizes a loop runs on one thread: forking costs more than it saves.
  static constexpr long parallel_grains = 4096, parallel_slots = 2048;

  using Table = ContactTable<Record>;
  Table pairs_, walls_;
  std::vector<Record> closed_pairs_, closed_walls_;
  std::vector<std::vector<Record>> closed_parts_;
  typename CellGrid::Grid grid_;
  mutable std::vector<Record> pair_view_, wall_view_;
  mutable bool pair_view_ok_ = false, wall_view_ok_ = false;
  mutable std::vector<std::uint32_t> where_;
  double closed_work_ = 0, gravity_work_ = 0;
  double spring_dt_ = 0;  // time over which springs move in this evaluation (0 at t = 0)
  double moved2_ = 0;     // largest squared displacement since the last build
  long builds_ = 0;

  void prepare() {
    Particles& p = particles;
    const std::size_t n = p.size();
    if constexpr (ledger) { p.v_old.resize(n); p.w_old.resize(n); }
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

  bool needs_build() const {
    if (builds_ == 0) return true;
    if (!Neighbours::rebuilds && !Scene::walls) return false;
    return 4.0 * moved2_ > skin * skin;  // moved more than skin / 2
  }

  void build() {
    Particles& p = particles;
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
        const std::vector<std::uint32_t> order = CellGrid::space_filling_order(p, grid_);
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
    pairs_.adopt(std::move(next), true, [&](const Record& c) {
      Record r = c;
      close<false>(r, closed_pairs_);
      closed_work_ += r.work;
    });
    if constexpr (Scene::walls) {
      Candidates w;
      detail::build_rows(p.size(), false, w, [&](std::size_t k, auto&& add) {
        for (std::uint32_t s = 0; s < walls.size(); ++s)
          if ((p.x[k] - walls[s].point).dot(walls[s].normal) < p.R[k] + skin) add(s, no_image);
      });
      walls_.adopt(std::move(w), false, [&](const Record& c) {
        Record r = c;
        close<true>(r, closed_walls_);
        closed_work_ += r.work;
      });
    }
    p.x_build = p.x;
    moved2_ = 0;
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

  // One side of a contact, as Eq. (2) sees it: velocity, spin, radius, and the rate
  // estimates of velocity-dependent models. A wall is a side at rest with zero radius.
  struct Side {
    Vec3 v, w, vr, wr;
    double R;
  };
  Side side(std::size_t k) const { return {particles.v[k], spin(k), vr(k), wr(k), particles.R[k]}; }
  static Side wall_side() { return {Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), 0.0}; }

  // The heart of the contact loop, shared by grain-grain and grain-wall contacts: given u_n,
  // xi_n and the two sides entering Eq. (2), evaluate the model and store f in the record.
  void evaluate(const Params& prm, Record& c, const Vec3& u, double xi_n, double m_eff, double m_t,
                const Side& a, const Side& b) const {
    NormalGeometry ng{xi_n, 0.0, m_eff};
    if constexpr (needs_rate) ng.rate = -(b.vr - a.vr).dot(u);  // Eq. (5)
    const double phi = Model::normal_force(prm, c.normal, ng);
    Vec3 f = phi * u;
    if constexpr (tangential) {
      const Vec3 u_mid = (c.u + u).normalized();
      const Vec3 vc = contact_velocity(u_mid, a.v, b.v, a.w, b.w, a.R, b.R);
      const TransportedSpring s = transport_spring(c.tangential.overlap, c.u, u, vc, spring_dt_);
      TangentialGeometry tg{s.overlap, s.increment, Vec3::Zero(), m_t};
      if constexpr (needs_rate)
        tg.rate = -tangential_part(contact_velocity(u, a.vr, b.vr, a.wr, b.wr, a.R, b.R), u);  // Eq. (6)
      const Vec3 ft = Model::tangential_force(prm, c.tangential.state, tg, phi);
      c.tangential.overlap = tg.overlap;
      c.tangential.force = ft;
      f += ft;
    }
    c.jumped = c.u.dot(u) < std::sqrt(0.5);
    c.u = u;
    c.force = f;
    c.overlap = xi_n;
    c.normal_force = phi;
    c.m_eff = m_eff;
  }

  // A contact whose overlap is gone: bring the normal law to zero overlap (so its path and
  // ledger end at the origin), drop what the tangential spring still held, keep the record.
  template <bool Wall>
  void close(Record& c, std::vector<Record>& closed) const {
    const double rate = Wall ? -vr(c.i).dot(c.u) : -(vr(c.j) - vr(c.i)).dot(c.u);  // dxi_n/dt
    Model::normal_force(Wall ? wall_params : params, c.normal, NormalGeometry{0.0, rate, c.m_eff});
    c.normal.ledger.stored = 0.0;
    if constexpr (tangential) c.tangential.state.ledger.stored = 0.0;
    c.overlap = 0.0;
    c.normal_force = 0.0;
    c.force.setZero();
    closed.push_back(c);
  }

  // The slot loop, for grain pairs or grain-wall pairs: overlap, evaluate in place, exchange.
  template <bool Wall>
  void evaluate_slots(Table& T, std::vector<Record>& closed) {
    const Particles& p = particles;
    const long n = static_cast<long>(T.grains());
    const Vec3 L = box.length();
    std::uint32_t bad = std::numeric_limits<std::uint32_t>::max();
    auto row = [&](long i, std::vector<Record>& mine, std::uint32_t& worst) {
      for (std::uint32_t e = T.rows.row[i]; e < T.rows.row[i + 1]; ++e) {
        const std::uint32_t j = T.rows.other[e];
        Record& c = T.rec[e];
        double xi_n, r_min;
        Vec3 u;
        if constexpr (Wall) {
          const dem::Wall& w = walls[j];
          xi_n = p.R[i] - (p.x[i] - w.point).dot(w.normal);
          u = w.normal;
          r_min = p.R[i];
        } else {
          Vec3 d = p.x[j] - p.x[i];
          if constexpr (any_periodic) d += image_shift(T.rows.image[e], L);
          const double reach = p.R[i] + p.R[j], r2 = d.squaredNorm();
          xi_n = 0.0;
          if (r2 < reach * reach) {
            const double dist = std::sqrt(r2);
            xi_n = reach - dist;
            u = d / dist;
          }
          r_min = std::min(p.R[i], p.R[j]);
        }
        if (xi_n > 0.0) {
          if (!c.active) {
            c = Record{};
            c.active = true;
            c.u = u;
          }
          c.i = static_cast<std::uint32_t>(i);
          c.j = j;
          if constexpr (!Wall) {
            if constexpr (any_periodic) c.image = T.rows.image[e];
            const double m_eff = 1.0 / (p.inv_m[i] + p.inv_m[j]);
            const double m_t = 1.0 / (1.0 / m_eff + r2_over_I(i) + r2_over_I(j));
            evaluate(params, c, u, xi_n, m_eff, m_t, side(i), side(j));
          } else {
            // A wall is grain 1 of the paper, at rest and of infinite mass: m_eff is the
            // grain's mass.
            const double m_t = 1.0 / (p.inv_m[i] + r2_over_I(i));
            evaluate(wall_params, c, u, xi_n, p.m[i], m_t, wall_side(), side(i));
          }
          T.out[e].f = c.force;
          if constexpr (rotation && tangential) T.out[e].arm = -c.u.cross(c.force);
          if (c.overlap > 0.5 * r_min || c.jumped) worst = std::min(worst, e);
        } else if (c.active) {
          close<Wall>(c, mine);
          c.active = false;
          T.out[e] = Exchange{};
        }
      }
    };
#ifdef _OPENMP
    const int nt = static_cast<long>(T.slots()) > parallel_slots ? omp_get_max_threads() : 1;
#else
    const int nt = 1;
#endif
    closed_parts_.resize(std::max<std::size_t>(closed_parts_.size(), nt));
    for (auto& part : closed_parts_) part.clear();
    if (nt > 1) {
#pragma omp parallel num_threads(nt) reduction(min : bad)
      {
        std::vector<Record>& mine = closed_parts_[omp_get_thread_num()];
#pragma omp for schedule(static)
        for (long i = 0; i < n; ++i) row(i, mine, bad);
      }
    } else {
      for (long i = 0; i < n; ++i) row(i, closed_parts_[0], bad);
    }
    for (auto& part : closed_parts_)  // thread blocks are contiguous and in order: slot order
      for (Record& c : part) {
        closed_work_ += c.work;
        closed.push_back(std::move(c));
      }
    if (bad != std::numeric_limits<std::uint32_t>::max()) check_contact(T.rec[bad], Wall);
  }

  // An overlap beyond half the smaller radius, or a contact normal that turns by more than 45
  // degrees in one step, means the grains are going through each other (an impact too fast for
  // the stiffness, or a step too long for the motion): Eqs. (1)-(2) then no longer describe two
  // touching spheres, and every result after that would be meaningless. (Soft-sphere overlaps
  // are meant to be a small fraction of the radius; the column's are 1e-4 of it.)
  void check_contact(const Record& c, bool wall) const {
    const auto& id = particles.id;
    throw std::runtime_error("at t = " + fmt(time) + " s grain " + std::to_string(id[c.i]) + " and " +
                             (wall ? "wall " + std::to_string(c.j) : "grain " + std::to_string(id[c.j])) +
                             (c.jumped ? ": the contact normal turned by more than 45 degrees in one step"
                                       : " overlap by " + fmt(c.overlap) + " m, more than half a radius") +
                             "; the grains go through each other (contact too soft for this impact: shorter --t-c or lower speed)");
  }

  // Newton's third law and the torques of Eq. (17): each grain gathers, in a fixed order,
  // -f of its own row's slots, +f of its column's, +f of its walls'.
  void gather() {
    Particles& p = particles;
    const long n = static_cast<long>(p.size());
    const Table& P = pairs_;
    const Table& W = walls_;
    for_each_index(n, parallel_grains, [&](long k) {
      Vec3 F = Scene::gravity ? Vec3(p.m[k] * gravity) : Vec3::Zero();
      Vec3 arm = Vec3::Zero();
      for (std::uint32_t e = P.rows.row[k]; e < P.rows.row[k + 1]; ++e) {
        F -= P.out[e].f;
        if constexpr (rotation && tangential) arm += P.out[e].arm;
      }
      for (std::uint32_t s = P.col[k]; s < P.col[k + 1]; ++s) {
        const Exchange& x = P.out[P.col_slot[s]];
        F += x.f;
        if constexpr (rotation && tangential) arm += x.arm;
      }
      if constexpr (Scene::walls)
        for (std::uint32_t e = W.rows.row[k]; e < W.rows.row[k + 1]; ++e) {
          F += W.out[e].f;
          if constexpr (rotation && tangential) arm += W.out[e].arm;
        }
      p.f[k] = F;
      if constexpr (rotation) p.t[k] = p.R[k] * arm;
    });
  }

  // Work on each contact over one kick of length h: -h f . (v_c before + v_c after)/2, the
  // contact's exact share of the kinetic energy change (see kick()).
  void book_kick(double h) {
    const Particles& p = particles;
    auto mean_v = [&](std::size_t k) -> Vec3 { return 0.5 * (p.v[k] + p.v_old[k]); };
    auto mean_w = [&](std::size_t k) -> Vec3 {
      if constexpr (rotation) return 0.5 * (p.w[k] + p.w_old[k]); else return Vec3::Zero();
    };
    for (std::size_t e = 0; e < pairs_.slots(); ++e) {
      Record& c = pairs_.rec[e];
      if (!c.active) continue;
      const Vec3 vc = contact_velocity(c.u, mean_v(c.i), mean_v(c.j), mean_w(c.i), mean_w(c.j),
                                       p.R[c.i], p.R[c.j]);
      c.work -= h * c.force.dot(vc);
    }
    if constexpr (Scene::walls)
      for (std::size_t e = 0; e < walls_.slots(); ++e) {
        Record& c = walls_.rec[e];
        if (!c.active) continue;
        const Vec3 vc = contact_velocity(c.u, Vec3::Zero(), mean_v(c.i), Vec3::Zero(),
                                         mean_w(c.i), 0.0, p.R[c.i]);
        c.work -= h * c.force.dot(vc);
      }
    if constexpr (Scene::gravity)
      for (std::size_t k = 0; k < p.size(); ++k)
        gravity_work_ += h * p.m[k] * gravity.dot(mean_v(k));
  }

  static std::size_t count_active(const Table& T) {
    std::size_t n = 0;
    for (const Record& c : T.rec) n += c.active;
    return n;
  }
  static const std::vector<Record>& view(const Table& T, std::vector<Record>& v, bool& ok) {
    if (!ok) {
      v.clear();
      for (const Record& c : T.rec)
        if (c.active) v.push_back(c);
      ok = true;
    }
    return v;
  }
};

}  // namespace dem
