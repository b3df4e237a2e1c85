// What the computes see of the pair styles and wall fixes: their contacts' figures, model-free.
// Output only, so one virtual call per contact per output step is fine.
#pragma once

#include <array>
#include <cstdint>
#include <functional>

#include "../../models/common.hpp"
#include "contact.hpp"

namespace dem::lmp {

struct ContactRow {
  std::int64_t id1 = 0, id2 = 0;  // grains 1 and 2 (id1 = 0: a wall)
  int local2 = -1;                // local index of grain 2 on this rank (owned or ghost)
  double overlap = 0, normal_force = 0, tangential_force = 0;
  double release_overlap = 0;     // overlap at which the force stops (Walton's plastic overlap)
  Ledger normal, tangential;
  int branch = 0;
};

class ContactSource {
 public:
  virtual ~ContactSource() = default;
  // This rank's open contacts; over all ranks every contact is visited exactly once.
  virtual void for_each_contact(const std::function<void(const ContactRow&)>& visit) = 0;
  // Collective: bring the ledgers of contacts that ended on ghost copies to the owners.
  virtual void flush_closed() {}
  // Ledger of the ended contacts whose grain 2 is owned atom i (after flush_closed).
  virtual ClosedLedger closed(int i) const = 0;
};

// A row's figures in the order the computes print them.
inline std::array<double, 8> ledger_columns(const Ledger& n, const Ledger& t) {
  return {n.work_in, n.work_returned, n.stored, n.dissipated(),
          t.work_in, t.work_returned, t.stored, t.dissipated()};
}
inline std::array<double, 8> ledger_columns(const ClosedLedger& c) {
  return {c.normal_in, c.normal_returned, 0.0, c.normal_in - c.normal_returned,
          c.tangential_in, c.tangential_returned, 0.0, c.tangential_in - c.tangential_returned};
}

template <class Model>
ContactRow row_of(const typename Model::Params& p, const ContactRecord<Model>& c, int local2) {
  ContactRow r;
  r.id1 = c.id1;
  r.id2 = c.id2;
  r.local2 = local2;
  r.overlap = c.overlap;
  r.normal_force = c.normal_force;
  r.tangential_force = c.tangential_force.norm();
  r.release_overlap = Model::release_overlap(p, c.normal, c.m_eff);
  r.normal = c.normal.ledger;
  r.tangential = c.tangential.ledger;
  r.branch = branch_of(c.normal);
  return r;
}

}  // namespace dem::lmp
