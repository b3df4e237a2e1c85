// The simulator: owns the particles, walls and contacts, and every loop over them.
//
//   Simulator<Model, Scene, Integrator>
//
// Model: a force law of models/ (Params, NormalState, TangentialState, normal_force,
// tangential_force). Scene: compile-time traits saying what the scene needs (see SceneTraits);
// what it does not need is not compiled in. Integrator: the order in which the simulator's
// kicks, drifts and force evaluations are called (integrator.hpp). No virtual call anywhere:
// one binary per (case, model).
#pragma once

#include <algorithm>
#include <cstdint>
#include <string>
#include <stdexcept>
#include <type_traits>
#include <vector>

#include "../models/common.hpp"
#include "integrator.hpp"
#include "kinematics.hpp"
#include "neighbours.hpp"
#include "particles.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace dem {

// What a scene may ask for. Derive and override.
// The hook of a case that observes nothing.
struct NoHook {
  template <class Sim>
  void operator()(const Sim&) const {}
};

struct SceneTraits {
  static constexpr bool rotation = true;       // spins and torques
  static constexpr bool tangential = true;     // tangential forces and springs (Eqs. 3, 6, 8)
  static constexpr bool gravity = false;
  static constexpr bool walls = false;
  static constexpr bool energy_ledger = false; // exact discrete work per contact (see below)
  using Neighbours = AllPairs;
};

struct NoTangential {};

template <class Model>
struct TangentialContact {
  typename Model::TangentialState state{};
  Vec3 overlap = Vec3::Zero();  // xi_t
  Vec3 force = Vec3::Zero();    // phi_t (after the Coulomb limit)
};

// One contact, alive while the grains overlap. i is a grain; j a grain (i < j) or a wall index.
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
  bool jumped = false;         // u_n turned by more than 45 degrees in one step (see too_deep)
  std::uint64_t key() const { return (std::uint64_t(i) << 32) | j; }
};

template <class Model, class Scene, class Integrator = VelocityVerlet>
class Simulator {
 public:
  using model_type = Model;
  using scene_type = Scene;
  using Params = typename Model::Params;
  static constexpr bool rotation = Scene::rotation;
  static constexpr bool tangential = Scene::tangential;
  static constexpr bool ledger = Scene::energy_ledger;
  static constexpr bool needs_rate = Model::needs_rate;
  using Record = Contact<Model, tangential>;

  Particles particles;
  std::vector<Wall> walls;
  Vec3 gravity = Vec3::Zero();
  Params params;
  double dt = 0, time = 0;
  long steps = 0;

  Simulator(const Params& p, double time_step) : params(p), dt(time_step) {}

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

  const std::vector<Record>& pair_contacts() const { return pairs_; }
  const std::vector<Record>& wall_contacts() const { return wall_contacts_; }
  // Contacts that ended during the last step, as they were when they ended: the overlap went
  // back to zero and the law was brought there (its ledger is complete).
  const std::vector<Record>& closed_pairs() const { return closed_pairs_; }
  const std::vector<Record>& closed_wall_contacts() const { return closed_walls_; }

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
    for (const auto& c : pairs_) w += c.work;
    for (const auto& c : wall_contacts_) w += c.work;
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
    for (std::size_t k = 0; k < p.size(); ++k) {
      p.v[k] += (h / p.m[k]) * p.f[k];
      if constexpr (rotation) p.w[k] += (h / p.I[k]) * p.t[k];
    }
    if constexpr (ledger) book_kick(h);
  }
  void drift(double h) {
    for (std::size_t k = 0; k < particles.size(); ++k) particles.x[k] += h * particles.v[k];
  }
  // Velocity at the time the next forces act, for velocity-dependent forces: v + h F/m with
  // last step's F. After the first half kick this is v(t) + dt a(t) = v(t+dt) + O(dt^2), so a
  // dashpot sees a second-order velocity (the half-step velocity would only be first order).
  void predict_rates(double h) {
    if constexpr (needs_rate) {
      Particles& p = particles;
      for (std::size_t k = 0; k < p.size(); ++k) {
        p.v_rate[k] = p.v[k] + (h / p.m[k]) * p.f[k];
        if constexpr (rotation) p.w_rate[k] = p.w[k] + (h / p.I[k]) * p.t[k];
      }
    }
  }
  void compute_forces() {
    update_pair_contacts();
    if constexpr (Scene::walls) update_wall_contacts();
    accumulate();
  }

 private:
  std::vector<Record> pairs_, wall_contacts_, next_, closed_pairs_, closed_walls_;
  PairList candidates_;
  double closed_work_ = 0, gravity_work_ = 0;
  double spring_dt_ = 0;  // time over which springs move in this evaluation (0 at t = 0)

  void prepare() {
    const std::size_t n = particles.size();
    if constexpr (ledger) { particles.v_old.resize(n); particles.w_old.resize(n); }
    if constexpr (needs_rate) {
      particles.v_rate = particles.v;
      particles.w_rate = particles.w;
    }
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
    if constexpr (rotation) return particles.R[k] * particles.R[k] / particles.I[k]; else return 0.0;
  }

  // The heart of the contact loop, shared by grain-grain and grain-wall contacts: given u_n,
  // xi_n and the velocities entering Eq. (2), evaluate the model and store f in the record.
  // v1, w1 and R1 belong to grain 1 (zero for a wall).
  void evaluate(Record& c, const Vec3& u, double xi_n, double m_eff, double m_t, const Vec3& v1,
                const Vec3& w1, double R1, const Vec3& v2, const Vec3& w2, double R2,
                const Vec3& v1r, const Vec3& w1r, const Vec3& v2r, const Vec3& w2r) {
    NormalGeometry ng{xi_n, 0.0, m_eff};
    if constexpr (needs_rate) ng.rate = -(v2r - v1r).dot(u);  // Eq. (5)
    const double phi = Model::normal_force(params, c.normal, ng);
    Vec3 f = phi * u;
    if constexpr (tangential) {
      const Vec3 u_mid = (c.u + u).normalized();
      const Vec3 vc = contact_velocity(u_mid, v1, v2, w1, w2, R1, R2);
      const TransportedSpring s = transport_spring(c.tangential.overlap, c.u, u, vc, spring_dt_);
      TangentialGeometry tg{s.overlap, s.increment, Vec3::Zero(), m_t};
      if constexpr (needs_rate)
        tg.rate = -tangential_part(contact_velocity(u, v1r, v2r, w1r, w2r, R1, R2), u);  // Eq. (6)
      const Vec3 ft = Model::tangential_force(params, c.tangential.state, tg, phi);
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
  // `rate` is dxi_n/dt now (only used by rate models).
  void close(Record c, double rate, std::vector<Record>& closed) {
    Model::normal_force(params, c.normal, NormalGeometry{0.0, rate, c.m_eff});
    c.normal.ledger.stored = 0.0;
    if constexpr (tangential) c.tangential.state.ledger.stored = 0.0;
    c.overlap = 0.0;
    c.normal_force = 0.0;
    c.force.setZero();
    closed_work_ += c.work;
    closed.push_back(c);
  }

  // Merge the candidates (visit(emit) calls emit(i, j) in ascending order) with last step's
  // sorted contacts: histories survive, new contacts start empty with u_n = normal(i, j), those
  // whose overlap(i, j) is gone close, and the kept ones carry this step's overlap. Linear in
  // the number of contacts.
  template <class Visit, class Overlap, class Normal, class Rate>
  void merge(std::vector<Record>& list, std::vector<Record>& closed, Visit&& visit, Overlap&& overlap,
             Normal&& normal, Rate&& rate) {
    closed.clear();
    next_.clear();
    auto old = list.begin();
    visit([&](std::uint32_t i, std::uint32_t j) {
      const std::uint64_t key = (std::uint64_t(i) << 32) | j;
      for (; old != list.end() && old->key() < key; ++old) close(*old, rate(*old), closed);
      const bool known = old != list.end() && old->key() == key;
      const double xi_n = overlap(i, j);
      if (xi_n > 0.0) {
        if (known) next_.push_back(*old);
        else {
          Record c;
          c.i = i;
          c.j = j;
          c.u = normal(i, j);
          next_.push_back(c);
        }
        next_.back().overlap = xi_n;  // this step's, for the evaluation
      } else if (known) {
        close(*old, rate(*old), closed);
      }
      if (known) ++old;
    });
    for (; old != list.end(); ++old) close(*old, rate(*old), closed);
    list.swap(next_);
  }

  void update_pair_contacts() {
    const Particles& p = particles;
    Scene::Neighbours::candidates(p, candidates_);
    merge(
        pairs_, closed_pairs_,
        [&](auto&& emit) { for (const auto& [i, j] : candidates_) emit(i, j); },
        [&](std::uint32_t i, std::uint32_t j) { return p.R[i] + p.R[j] - (p.x[j] - p.x[i]).norm(); },
        [&](std::uint32_t i, std::uint32_t j) { return Vec3((p.x[j] - p.x[i]).normalized()); },
        [&](const Record& c) { return -(vr(c.j) - vr(c.i)).dot(c.u); });

    // Each contact writes only its own record: safe to spread over threads, and the result
    // does not depend on how (the sums over contacts are done afterwards, in order).
    const long n = static_cast<long>(pairs_.size());
#pragma omp parallel for schedule(static) if (n > 2048)
    for (long k = 0; k < n; ++k) {
      Record& c = pairs_[k];
      const std::uint32_t i = c.i, j = c.j;
      const double dist = p.R[i] + p.R[j] - c.overlap;  // the merge measured it
      const double m_eff = effective_mass(p.m[i], p.m[j]);
      const double m_t = tangential_mass(m_eff, r2_over_I(i), r2_over_I(j));
      evaluate(c, (p.x[j] - p.x[i]) / dist, c.overlap, m_eff, m_t, p.v[i], spin(i), p.R[i], p.v[j],
               spin(j), p.R[j], vr(i), wr(i), vr(j), wr(j));
    }
  }

  void update_wall_contacts() {
    const Particles& p = particles;
    auto height = [&](std::uint32_t i, std::uint32_t w) { return (p.x[i] - walls[w].point).dot(walls[w].normal); };
    merge(
        wall_contacts_, closed_walls_,
        [&](auto&& emit) {
          for (std::uint32_t i = 0; i < p.size(); ++i)
            for (std::uint32_t w = 0; w < walls.size(); ++w) emit(i, w);
        },
        [&](std::uint32_t i, std::uint32_t w) { return p.R[i] - height(i, w); },
        [&](std::uint32_t, std::uint32_t w) { return walls[w].normal; },
        [&](const Record& c) { return -vr(c.i).dot(c.u); });

    // A wall is grain 1 of the paper, at rest and of infinite mass: m_eff is the grain's mass.
    const Vec3 zero = Vec3::Zero();
    for (Record& c : wall_contacts_) {
      const std::uint32_t i = c.i;
      const double m_t = tangential_mass(p.m[i], 0.0, r2_over_I(i));
      evaluate(c, walls[c.j].normal, c.overlap, p.m[i], m_t, zero, zero, 0.0, p.v[i], spin(i), p.R[i], zero,
               zero, vr(i), wr(i));
    }
  }

  // An overlap beyond half the smaller radius, or a contact normal that turns by more than 45
  // degrees in one step, means the grains are going through each other (an impact too fast for
  // the stiffness, or a step too long for the motion): Eqs. (1)-(2) then no longer describe two
  // touching spheres, and every result after that would be meaningless. (Soft-sphere overlaps
  // are meant to be a small fraction of the radius; the column's are 1e-4 of it.)
  void check_contact(const Record& c, double radius, bool wall) const {
    if (c.overlap <= 0.5 * radius && !c.jumped) return;
    throw std::runtime_error("at t = " + fmt(time) + " s grain " + std::to_string(c.i) + " and " +
                             (wall ? "wall " : "grain ") + std::to_string(c.j) +
                             (c.jumped ? ": the contact normal turned by more than 45 degrees in one step"
                                       : " overlap by " + fmt(c.overlap) + " m, more than half a radius") +
                             "; the grains go through each other (contact too soft for this impact: shorter --t-c or lower speed)");
  }

  // Newton's third law and the torques of Eq. (17), summed in contact order.
  void accumulate() {
    Particles& p = particles;
    for (std::size_t k = 0; k < p.size(); ++k) {
      p.f[k] = Scene::gravity ? Vec3(p.m[k] * gravity) : Vec3::Zero();
      if constexpr (rotation) p.t[k].setZero();
    }
    for (const Record& c : pairs_) {
      check_contact(c, std::min(p.R[c.i], p.R[c.j]), false);
      p.f[c.i] -= c.force;
      p.f[c.j] += c.force;
      if constexpr (rotation && tangential) {
        const Vec3 arm = -c.u.cross(c.force);  // I w' = -R u_n ^ f for both grains
        p.t[c.i] += p.R[c.i] * arm;
        p.t[c.j] += p.R[c.j] * arm;
      }
    }
    if constexpr (Scene::walls)
      for (const Record& c : wall_contacts_) {
        check_contact(c, p.R[c.i], true);
        p.f[c.i] += c.force;
        if constexpr (rotation && tangential) p.t[c.i] -= p.R[c.i] * c.u.cross(c.force);
      }
  }

  // Work on each contact over one kick of length h: -h f . (v_c before + v_c after)/2, the
  // contact's exact share of the kinetic energy change (see kick()).
  void book_kick(double h) {
    const Particles& p = particles;
    auto mean_v = [&](std::size_t k) { return 0.5 * (p.v[k] + p.v_old[k]); };
    auto mean_w = [&](std::size_t k) -> Vec3 {
      if constexpr (rotation) return 0.5 * (p.w[k] + p.w_old[k]); else return Vec3::Zero();
    };
    for (Record& c : pairs_) {
      const Vec3 vc = contact_velocity(c.u, mean_v(c.i), mean_v(c.j), mean_w(c.i), mean_w(c.j),
                                       p.R[c.i], p.R[c.j]);
      c.work -= h * c.force.dot(vc);
    }
    if constexpr (Scene::walls)
      for (Record& c : wall_contacts_) {
        const Vec3 vc = contact_velocity(c.u, Vec3::Zero(), mean_v(c.i), Vec3::Zero(),
                                         mean_w(c.i), 0.0, p.R[c.i]);
        c.work -= h * c.force.dot(vc);
      }
    if constexpr (Scene::gravity)
      for (std::size_t k = 0; k < p.size(); ++k)
        gravity_work_ += h * p.m[k] * gravity.dot(mean_v(k));
  }
};

}  // namespace dem
