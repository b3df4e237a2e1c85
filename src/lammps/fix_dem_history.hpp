// Contact history for the dem/<model> pair styles: every contact's record (contact.hpp) kept
// across steps, neighbour-list rebuilds and MPI migration. Debian's liblammps-dev does not ship
// fix_neigh_history.h, so this is our own fix; it follows the scheme of LAMMPS's fix
// neigh/history (Plimpton et al.), with whole model records instead of a few doubles:
//
//  * Between rebuilds a record lives in `contacts`, found from the neighbour list through
//    `slots` (one int per listed pair: the record's index, or -1 if the pair does not touch).
//  * Before atoms migrate (pre_exchange, on rebuild steps) every record is copied to BOTH of
//    its grains, as a chain per atom (owned and ghost; with newton on, the ghost chains are
//    then sent to the owners by a variable-size reverse communication). Records travel with
//    their atoms in pack_exchange / unpack_exchange and follow LAMMPS's sort (copy_arrays).
//  * After the new list is built (post_neighbor) each listed pair looks up the other grain's id
//    in the chain of its owned grain i: wherever and however the pair is listed now, one of
//    its grains carries the record. Records are oriented by grain id (contact.hpp), so a pair
//    listed as (j, i) takes it unchanged.
//
// Each owned atom also carries the ledger of the contacts that ended with it as grain 2
// (ClosedLedger), so energy figures survive migration as well; a contact that ends on a ghost
// copy books it on the ghost, and flush_closed() sends that to the owner.
// Not supported: restart files (the history is not written; a restarted run starts fresh
// contacts) and minimisation.
#pragma once

#include <algorithm>
#include <cstring>
#include <string>
#include <vector>

#include "contact.hpp"
#include "lammps.hpp"

namespace dem::lmp {

template <class Model>
class FixDemHistory : public LAMMPS_NS::Fix {
 public:
  using Record = ContactRecord<Model>;
  static_assert(packable<Model>, "a contact record must be plain data to travel between ranks");
  static constexpr int words = int((sizeof(Record) + sizeof(double) - 1) / sizeof(double));

  std::vector<Record> contacts;  // records of the current neighbour list (some no longer used)

  FixDemHistory(LAMMPS_NS::LAMMPS* lmp, int narg, char** arg) : Fix(lmp, narg, arg) {
    if (narg != 3) error->all(DEM_FLERR, "fix " + std::string(style) + " is internal: created by its pair style");
    create_attribute = 1;
    maxexchange_dynamic = 1;
    comm_reverse = ClosedLedger::size;
    grow_arrays(atom->nmax);
    atom->add_callback(LAMMPS_NS::Atom::GROW);
    for (int i = 0; i < atom->nmax; ++i) set_arrays(i);
  }
  ~FixDemHistory() override { atom->delete_callback(id, LAMMPS_NS::Atom::GROW); }

  int setmask() override {
    using namespace LAMMPS_NS::FixConst;
    return PRE_EXCHANGE | POST_NEIGHBOR | POST_RUN;
  }
  void init() override {
    if (!atom->tag_enable) error->all(DEM_FLERR, std::string("pair dem/*: contact history needs atom ids"));
    newton_ = force->newton_pair;
  }

  void set_list(LAMMPS_NS::NeighList* list) { list_ = list; }
  // Slots of owned atom i's neighbours, aligned with list->firstneigh[i].
  int* slots_of(int i) { return slots_.data() + first_[i]; }
  bool ready() const { return ready_; }

  // A record for a new contact; records of ended contacts are reused, so a bed that goes
  // thousands of steps without a rebuild while contacts open and close does not grow them.
  int new_record() {
    if (!free_.empty()) {
      const int k = free_.back();
      free_.pop_back();
      contacts[k] = Record{};
      return k;
    }
    contacts.emplace_back();
    return int(contacts.size()) - 1;
  }
  // Called by the pair when a contact ends: its ledger goes to grain 2 (local index, possibly a
  // ghost with newton on), its record is free.
  void book_closed(int local2, const Record& c) { closed_[local2].add(c); }
  void release(int k) { free_.push_back(k); }
  const ClosedLedger& closed(int i) const { return closed_[i]; }

  // Collective: ledgers booked on ghost copies go to their owners (only while the ghosts are
  // the ones the list was built with: between borders and the next exchange).
  void flush_closed() {
    if (!newton_) return;
    mode_ = Mode::ledgers;
    comm->reverse_comm_fix(this, ClosedLedger::size);
    const int nlocal = atom->nlocal, nall = nlocal + atom->nghost;
    for (int i = nlocal; i < nall; ++i) closed_[i] = ClosedLedger{};
  }

  // Records of the list -> chains of both grains (then the owners' with newton on).
  void pre_exchange() override {
    store_.clear();
    for (int i = 0; i < nall_neigh_; ++i) { head_[i] = -1; count_[i] = 0; }
    if (ready_ && list_) {
      const int inum = list_->inum;
      for (int ii = 0; ii < inum; ++ii) {
        const int i = list_->ilist[ii];
        const int* jlist = list_->firstneigh[i];
        const int* slots = slots_of(i);
        for (int jj = 0; jj < list_->numneigh[i]; ++jj) {
          if (slots[jj] < 0) continue;
          const int j = jlist[jj] & NEIGHMASK;
          const Record& c = contacts[slots[jj]];
          link(i, c);
          if (newton_ || j < nlocal_neigh_) link(j, c);
        }
      }
    }
    if (newton_) {
      mode_ = Mode::records;
      comm->reverse_comm_fix_variable(this);
      flush_closed();
    }
    int most = 0;
    for (int i = 0; i < nlocal_neigh_; ++i) most = std::max(most, count_[i]);
    maxexchange = 1 + ClosedLedger::size + words * most;
    // Atoms another fix may have added at this pre_exchange carry nothing yet.
    for (int i = nlocal_neigh_; i < atom->nlocal; ++i) set_arrays(i);
  }

  // New list: find each touching pair's record in the chain of its owned grain.
  void post_neighbor() override {
    const int nlocal = atom->nlocal, nall = nlocal + atom->nghost;
    nlocal_neigh_ = nlocal;
    nall_neigh_ = nall;
    contacts.clear();
    free_.clear();
    slots_.clear();
    first_.assign(nlocal, 0);
    const LAMMPS_NS::tagint* tag = atom->tag;
    const int inum = list_->inum;
    for (int ii = 0; ii < inum; ++ii) {
      const int i = list_->ilist[ii];
      const int* jlist = list_->firstneigh[i];
      first_[i] = int(slots_.size());
      for (int jj = 0; jj < list_->numneigh[i]; ++jj) {
        const int j = jlist[jj] & NEIGHMASK;
        const std::int64_t lo = std::min(tag[i], tag[j]), hi = std::max(tag[i], tag[j]);
        int found = -1;
        for (int s = head_[i]; s >= 0; s = store_[s].next)
          if (store_[s].record.id1 == lo && store_[s].record.id2 == hi) { found = s; break; }
        if (found < 0) { slots_.push_back(-1); continue; }
        slots_.push_back(int(contacts.size()));
        contacts.push_back(store_[found].record);
        store_[found].record.id1 = -1;  // taken: a pair listed twice (tiny periodic box) does not clone it
      }
    }
    for (int i = nlocal; i < nall; ++i) closed_[i] = ClosedLedger{};
    ready_ = true;
  }
  void setup_post_neighbor() override { post_neighbor(); }
  // Between runs the records wait in the chains (atoms may be deleted, the list re-created).
  void post_run() override { pre_exchange(); }

  // --- per-atom arrays ------------------------------------------------------------------
  void grow_arrays(int nmax) override {
    head_.resize(nmax, -1);
    count_.resize(nmax, 0);
    closed_.resize(nmax);
  }
  void copy_arrays(int i, int j, int) override {
    head_[j] = head_[i];
    count_[j] = count_[i];
    closed_[j] = closed_[i];
  }
  void set_arrays(int i) override {
    head_[i] = -1;
    count_[i] = 0;
    closed_[i] = ClosedLedger{};
  }
  int pack_exchange(int i, double* buf) override {
    int m = 0;
    buf[m++] = count_[i];
    std::memcpy(buf + m, closed_[i].data(), sizeof(ClosedLedger));
    m += ClosedLedger::size;
    for (int s = head_[i]; s >= 0; s = store_[s].next) m += pack(store_[s].record, buf + m);
    return m;
  }
  int unpack_exchange(int n, double* buf) override {
    int m = 0;
    const int count = int(buf[m++]);
    std::memcpy(closed_[n].data(), buf + m, sizeof(ClosedLedger));
    m += ClosedLedger::size;
    head_[n] = -1;
    count_[n] = 0;
    for (int k = 0; k < count; ++k) m += unpack(buf + m, n);
    return m;
  }

  // --- reverse communication: ghost chains (variable size) or ghost ledgers (fixed) -------
  int pack_reverse_comm_size(int n, int first) override {
    int m = 0;
    for (int i = first; i < first + n; ++i) m += 1 + words * count_[i];
    return m;
  }
  int pack_reverse_comm(int n, int first, double* buf) override {
    int m = 0;
    for (int i = first; i < first + n; ++i) {
      if (mode_ == Mode::ledgers) {
        std::memcpy(buf + m, closed_[i].data(), sizeof(ClosedLedger));
        m += ClosedLedger::size;
        continue;
      }
      buf[m++] = count_[i];
      for (int s = head_[i]; s >= 0; s = store_[s].next) m += pack(store_[s].record, buf + m);
    }
    return m;
  }
  void unpack_reverse_comm(int n, int* list, double* buf) override {
    int m = 0;
    for (int k = 0; k < n; ++k) {
      const int j = list[k];
      if (mode_ == Mode::ledgers) {
        double* d = closed_[j].data();
        for (int q = 0; q < ClosedLedger::size; ++q) d[q] += buf[m++];
        continue;
      }
      const int count = int(buf[m++]);
      for (int r = 0; r < count; ++r) m += unpack(buf + m, j);
    }
  }

  double memory_usage() override {
    return double(contacts.capacity() * sizeof(Record) + store_.capacity() * sizeof(Stored) +
                  slots_.capacity() * sizeof(int) + head_.capacity() * (2 * sizeof(int) + sizeof(ClosedLedger)));
  }

 private:
  struct Stored {
    Record record;
    int next;
  };
  enum class Mode { records, ledgers };

  LAMMPS_NS::NeighList* list_ = nullptr;
  std::vector<int> slots_, first_, free_;
  std::vector<Stored> store_;          // the chains
  std::vector<int> head_, count_;      // per atom (owned + ghost)
  std::vector<ClosedLedger> closed_;   // per atom
  int nlocal_neigh_ = 0, nall_neigh_ = 0;
  int newton_ = 1;
  bool ready_ = false;
  Mode mode_ = Mode::records;

  void link(int atom_index, const Record& c) {
    store_.push_back({c, head_[atom_index]});
    head_[atom_index] = int(store_.size()) - 1;
    ++count_[atom_index];
  }
  static int pack(const Record& c, double* buf) {
    std::memcpy(buf, &c, sizeof(Record));
    return words;
  }
  int unpack(const double* buf, int atom_index) {
    Record c;
    std::memcpy(static_cast<void*>(&c), buf, sizeof(Record));  // plain bytes: see packable
    link(atom_index, c);
    return words;
  }
};

}  // namespace dem::lmp
