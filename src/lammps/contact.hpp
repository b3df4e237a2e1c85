// One contact as the LAMMPS adapter stores it, and its evaluation. Nothing of LAMMPS here:
// this is the engine's contact record and contact loop body (src/simulator.hpp, evaluate and
// close) restated for an engine that hands over grains one pair at a time.
//
// The record is plain data (the model's NormalState and TangentialState, the tangential spring
// xi_t and the last contact normal u_n), so the history fix can move it between MPI ranks as
// bytes. Its orientation is fixed by the grain ids: grain 1 is the lower id (a wall has id 0),
// grain 2 the higher one, whichever of the two LAMMPS lists first and whichever rank owns
// them. Nothing in the state then changes sign when a pair is listed the other way round.
#pragma once

#include <cmath>
#include <cstdint>
#include <type_traits>

#include "../../models/common.hpp"
#include "../kinematics.hpp"

namespace dem::lmp {

template <class Model>
struct ContactRecord {
  std::int64_t id1 = 0, id2 = 0;  // grains 1 and 2 of the paper (id1 < id2; 0: a wall)
  typename Model::NormalState normal{};
  typename Model::TangentialState tangential{};
  Vec3 spring = Vec3::Zero();  // xi_t, Eq. (3)
  Vec3 u = Vec3::UnitZ();      // u_n at the last evaluation, Eq. (1)
  // The last evaluation, kept for output (computes, dumps); not needed to go on.
  double overlap = 0, normal_force = 0, m_eff = 0;
  Vec3 tangential_force = Vec3::Zero();
};

// Packed into MPI buffers as raw bytes (the history fix): it must stay plain: no pointer, no
// owned memory, nothing a destructor would release. (Eigen's fixed-size vectors declare copy
// constructors, so the record is not formally trivially copyable; their storage is three
// doubles, which is what the bytes carry. The models' states with bookkeeping extend their
// path state by inheritance, which is not standard layout but is still plain bytes.)
template <class Model>
inline constexpr bool packable = std::is_trivially_destructible_v<ContactRecord<Model>> &&
                                 !std::is_polymorphic_v<ContactRecord<Model>>;

// A grain as the contact sees it: velocity, spin, radius. A wall is grain 1 at rest, radius 0.
struct Side {
  Vec3 v = Vec3::Zero(), w = Vec3::Zero();
  double R = 0;
};

// Eqs. (1)-(8) for one contact; returns the force on grain 2 (-f on grain 1). The same steps as
// Simulator::evaluate, with one difference of integration: LAMMPS computes forces with the
// half-step velocities v(t + dt/2) (fix nve/sphere), and that is all a pair style sees, so the
// dashpot of a rate model sees them too; our engine feeds it a predicted v(t + dt). The spring
// increment uses the half-step velocities in both engines. `dt` is 0 while LAMMPS sets up a
// run (forces at the current state, no spring motion), as our engine does at t = 0.
template <class Model>
Vec3 evaluate(const typename Model::Params& p, ContactRecord<Model>& c, const Vec3& u,
              double overlap, double m_eff, double m_t, const Side& g1, const Side& g2,
              double dt) {
  NormalGeometry ng{overlap, 0.0, m_eff};
  if constexpr (Model::needs_rate) ng.rate = -(g2.v - g1.v).dot(u);  // Eq. (5)
  const double phi = Model::normal_force(p, c.normal, ng);
  const Vec3 u_mid = (c.u + u).normalized();
  const Vec3 vc = contact_velocity(u_mid, g1.v, g2.v, g1.w, g2.w, g1.R, g2.R);
  const TransportedSpring s = transport_spring(c.spring, c.u, u, vc, dt);
  TangentialGeometry tg{s.overlap, s.increment, Vec3::Zero(), m_t};
  if constexpr (Model::needs_rate)
    tg.rate = -tangential_part(contact_velocity(u, g1.v, g2.v, g1.w, g2.w, g1.R, g2.R), u);  // Eq. (6)
  const Vec3 ft = Model::tangential_force(p, c.tangential, tg, phi);
  c.spring = tg.overlap;
  c.u = u;
  c.overlap = overlap;
  c.normal_force = phi;
  c.tangential_force = ft;
  c.m_eff = m_eff;
  return phi * u + ft;
}

// LAMMPS recomputes the forces when a run is set up, also between two `run` commands of one
// deck, at the positions of the last step. A model evaluated again there would see the same
// overlap up to round-off (a periodic image shifted by a box length, a projection of a projected
// spring), and a path-dependent law such as the paper's model takes a change of one ulp for a
// reversal and leaves its unloading line. If the geometry is that of the last evaluation, the
// force is that force: `run 300` and `run 100` three times then give the same result.
template <class Model>
bool same_geometry(const ContactRecord<Model>& c, const Vec3& u, double overlap, double length) {
  return std::abs(overlap - c.overlap) <= 1e-12 * length && (u - c.u).norm() <= 1e-12;
}
template <class Model>
Vec3 last_force(const ContactRecord<Model>& c) {
  return c.normal_force * c.u + c.tangential_force;
}

// The overlap is gone: bring the normal law to zero overlap (its path and ledger end at the
// origin) and drop what the spring still held, as Simulator::close does. `rate` is dxi_n/dt
// now, along the last normal (rate models only).
template <class Model>
void close(const typename Model::Params& p, ContactRecord<Model>& c, double rate) {
  Model::normal_force(p, c.normal, NormalGeometry{0.0, rate, c.m_eff});
  c.normal.ledger.stored = 0.0;
  c.tangential.ledger.stored = 0.0;
  c.overlap = 0.0;
  c.normal_force = 0.0;
  c.tangential_force.setZero();
}

// Grains going through each other (Simulator::check_contact): an overlap beyond deepest_overlap
// (src/kinematics.hpp) of the smaller radius, or a normal that turned by more than 45 degrees
// in one step.
template <class Model>
bool too_deep(const ContactRecord<Model>& c, const Vec3& u_new, double overlap, double radius) {
  return overlap > deepest_overlap * radius || c.u.dot(u_new) < std::sqrt(0.5);
}

// The branch of Fig. 2 if the model has one (output only).
template <class State>
int branch_of(const State& s) {
  if constexpr (requires { s.branch; }) return static_cast<int>(s.branch);
  else return 0;
}

// Sums of the paper's ledger over contacts that ended: work in and returned per direction
// (dissipated = in - returned once a contact is over).
struct ClosedLedger {
  double normal_in = 0, normal_returned = 0, tangential_in = 0, tangential_returned = 0;
  static constexpr int size = 4;
  template <class Record>
  void add(const Record& c) {
    normal_in += c.normal.ledger.work_in;
    normal_returned += c.normal.ledger.work_returned;
    tangential_in += c.tangential.ledger.work_in;
    tangential_returned += c.tangential.ledger.work_returned;
  }
  double* data() { return &normal_in; }
};
static_assert(sizeof(ClosedLedger) == ClosedLedger::size * sizeof(double));

}  // namespace dem::lmp
