// Energy figures of the dem/<model> contacts for LAMMPS output: the paper's ledger per contact
// (Sec. VI: work in during loading, work returned during unloading, stored, dissipated =
// in - returned - stored), from the pair style and every dem/wall fix.
//
//   compute ID all dem/contacts   local array, one row per open contact (dump local):
//       1 id1 (0: a wall)  2 id2  3 overlap  4 normal force  5 |tangential force|
//       6 release overlap (the force stops there; Walton's plastic overlap)
//       7-10 normal work in, returned, stored, dissipated  11-14 the same, tangential
//       15 branch of Fig. 2 (legend in models/common.hpp; 0 for the viscoelastic model)
//   compute ID all dem/atom       per-atom array, columns 1-8 = 7-14 above, summed over the
//       contacts the atom is grain 2 of (the higher id; every wall contact), open and ended
//       (ended contacts' ledgers travel with the atom). In a chain such as the bead column,
//       atom k then holds contact k of the paper's numbering.
//   compute ID all dem/energy     global vector: 1 pair contacts, 2 wall contacts, 3-10 = 7-14
//       above summed over all contacts ever made (open and ended), 11 total dissipated
//       (normal + tangential).
#pragma once

#include <array>
#include <string>
#include <vector>

#include "lammps.hpp"
#include "source.hpp"

namespace dem::lmp {

// The pair style (if it is one of ours) and every fix that is.
inline std::vector<ContactSource*> contact_sources(LAMMPS_NS::LAMMPS* lmp) {
  std::vector<ContactSource*> out;
  if (auto* s = dynamic_cast<ContactSource*>(lmp->force->pair)) out.push_back(s);
  for (int k = 0; k < lmp->modify->nfix; ++k)
    if (auto* s = dynamic_cast<ContactSource*>(lmp->modify->fix[k])) out.push_back(s);
  return out;
}

class ComputeDemContacts : public LAMMPS_NS::Compute {
 public:
  static constexpr int columns = 15;
  ComputeDemContacts(LAMMPS_NS::LAMMPS* lmp, int narg, char** arg) : Compute(lmp, narg, arg) {
    if (narg != 3) error->all(DEM_FLERR, std::string("compute dem/contacts takes no arguments"));
    local_flag = 1;
    size_local_cols = columns;
    size_local_rows = 0;
  }
  void init() override {
    if (contact_sources(lmp).empty())
      error->all(DEM_FLERR, std::string("compute dem/contacts: no dem/<model> pair style or dem/wall fix defined"));
  }
  void compute_local() override {
    invoked_local = update->ntimestep;
    data_.clear();
    for (ContactSource* s : contact_sources(lmp))
      s->for_each_contact([&](const ContactRow& r) {
        const auto l = ledger_columns(r.normal, r.tangential);
        data_.insert(data_.end(), {double(r.id1), double(r.id2), r.overlap, r.normal_force,
                                   r.tangential_force, r.release_overlap});
        data_.insert(data_.end(), l.begin(), l.end());
        data_.push_back(r.branch);
      });
    size_local_rows = int(data_.size() / columns);
    rows_.resize(size_local_rows);
    for (int k = 0; k < size_local_rows; ++k) rows_[k] = data_.data() + std::size_t(k) * columns;
    array_local = rows_.data();
  }
  double memory_usage() override { return double(data_.capacity() * sizeof(double)); }

 private:
  std::vector<double> data_;
  std::vector<double*> rows_;
};

class ComputeDemAtom : public LAMMPS_NS::Compute {
 public:
  static constexpr int columns = 8;
  ComputeDemAtom(LAMMPS_NS::LAMMPS* lmp, int narg, char** arg) : Compute(lmp, narg, arg) {
    if (narg != 3) error->all(DEM_FLERR, std::string("compute dem/atom takes no arguments"));
    peratom_flag = 1;
    size_peratom_cols = columns;
    comm_reverse = columns;
  }
  void init() override {
    if (contact_sources(lmp).empty())
      error->all(DEM_FLERR, std::string("compute dem/atom: no dem/<model> pair style or dem/wall fix defined"));
  }
  void compute_peratom() override {
    invoked_peratom = update->ntimestep;
    const int nlocal = atom->nlocal, nall = nlocal + atom->nghost;
    data_.assign(std::size_t(std::max(nall, 1)) * columns, 0.0);
    const auto sources = contact_sources(lmp);
    for (ContactSource* s : sources) {
      s->flush_closed();
      s->for_each_contact([&](const ContactRow& r) { add(r.local2, ledger_columns(r.normal, r.tangential)); });
    }
    if (force->newton_pair) comm->reverse_comm_compute(this);  // grain 2 may be a ghost
    for (ContactSource* s : sources)
      for (int i = 0; i < nlocal; ++i) add(i, ledger_columns(s->closed(i)));
    rows_.resize(std::max(nall, 1));
    for (int i = 0; i < int(rows_.size()); ++i) rows_[i] = data_.data() + std::size_t(i) * columns;
    array_atom = rows_.data();
  }
  int pack_reverse_comm(int n, int first, double* buf) override {
    int m = 0;
    for (int i = first; i < first + n; ++i)
      for (int c = 0; c < columns; ++c) buf[m++] = data_[std::size_t(i) * columns + c];
    return m;
  }
  void unpack_reverse_comm(int n, int* list, double* buf) override {
    int m = 0;
    for (int k = 0; k < n; ++k)
      for (int c = 0; c < columns; ++c) data_[std::size_t(list[k]) * columns + c] += buf[m++];
  }
  double memory_usage() override { return double(data_.capacity() * sizeof(double)); }

 private:
  std::vector<double> data_;
  std::vector<double*> rows_;
  void add(int i, const std::array<double, columns>& l) {
    for (int c = 0; c < columns; ++c) data_[std::size_t(i) * columns + c] += l[c];
  }
};

class ComputeDemEnergy : public LAMMPS_NS::Compute {
 public:
  static constexpr int size = 11;
  ComputeDemEnergy(LAMMPS_NS::LAMMPS* lmp, int narg, char** arg) : Compute(lmp, narg, arg) {
    if (narg != 3) error->all(DEM_FLERR, std::string("compute dem/energy takes no arguments"));
    vector_flag = 1;
    size_vector = size;
    extvector = 1;
    vector = values_.data();
  }
  void init() override {
    if (contact_sources(lmp).empty())
      error->all(DEM_FLERR, std::string("compute dem/energy: no dem/<model> pair style or dem/wall fix defined"));
  }
  void compute_vector() override {
    invoked_vector = update->ntimestep;
    std::array<double, size> mine{};
    auto add = [&](const std::array<double, 8>& l) {
      for (int c = 0; c < 8; ++c) mine[2 + c] += l[c];
    };
    for (ContactSource* s : contact_sources(lmp)) {
      s->flush_closed();
      s->for_each_contact([&](const ContactRow& r) {
        mine[r.id1 == 0 ? 1 : 0] += 1.0;
        add(ledger_columns(r.normal, r.tangential));
      });
      for (int i = 0; i < atom->nlocal; ++i) add(ledger_columns(s->closed(i)));
    }
    mine[10] = mine[5] + mine[9];
    MPI_Allreduce(mine.data(), values_.data(), size, MPI_DOUBLE, MPI_SUM, world);
  }

 private:
  std::array<double, size> values_{};
};

}  // namespace dem::lmp
