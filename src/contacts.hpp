// The contact table: one slot per candidate pair of the neighbour list, holding that pair's
// contact record (its model state: plain data) while the grains overlap. Like LAMMPS's
// per-neighbour history, a slot is evaluated in place every step, so nothing is copied while
// contacts persist; only a rebuild of the candidate rows moves records, once, to their new
// slots (a linear merge per row: both rows are sorted by partner).
//
// Forces reach the grains without atomics and in a fixed order: each slot writes only its own
// exchange (the force on the partner and the torque arm), and each grain then gathers the
// slots of its own row and of its column (the transpose: slots where it is the partner). The
// sums therefore do not depend on the number of threads.
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

#include "neighbours.hpp"

namespace dem {

// What a slot hands to the two grains: the force f on the partner (-f on the row's grain) and
// the torque arm -u_n x f, which both grains multiply by their radius (Eq. 17).
struct Exchange {
  Vec3 f = Vec3::Zero();
  Vec3 arm = Vec3::Zero();
};

template <class Record>  // the slot state: plain data
struct ContactTable {
  Candidates rows;               // row[k] .. row[k+1]: slots of grain k, partners in `other`
  std::vector<Record> rec;       // one record per slot, meaningful while on[e]
  std::vector<std::uint8_t> on;  // 1 while the slot holds a contact (apart: the loop over
                                 // candidates that do not touch never reads their records)
  std::vector<Exchange> out;     // one exchange per slot, zero while not in contact
  std::vector<std::uint32_t> col{0}, col_slot;  // transpose: slots whose partner is k

  std::size_t slots() const { return rows.other.size(); }
  std::size_t grains() const { return rows.row.size() - 1; }

  // New candidate rows; records of active contacts move to the slot of the same pair. A
  // record whose pair is no longer a candidate is handed to `lost` (the simulator closes it;
  // with Verlet's criterion this cannot happen to a pair in contact).
  template <class Lost>
  void adopt(Candidates&& next, bool transpose, Lost&& lost) {
    std::vector<Record> old_rec;
    old_rec.swap(rec);
    struct Old { Candidates rows; std::vector<Exchange> out; std::vector<std::uint8_t> on; };
    const Old old_all{std::move(rows), std::move(out), std::move(on)};
    const Candidates& old = old_all.rows;
    rows = std::move(next);
    const std::size_t n = grains();
    rec.assign(slots(), Record{});
    out.assign(slots(), Exchange{});
    on.assign(slots(), 0);
    if (!old_rec.empty()) {
      const std::size_t old_n = old.row.size() - 1;
      for (std::size_t k = 0; k < old_n; ++k) {
        std::uint32_t e = rows.row[k];
        const std::uint32_t end = k < n ? rows.row[k + 1] : e;
        for (std::uint32_t o = old.row[k]; o < old.row[k + 1]; ++o) {
          if (!old_all.on[o]) continue;
          // One image of a partner at most is within reach (the periodic box is at least
          // three reaches wide), so the partner names the pair; its image code may differ
          // from the old one when a build wrapped one of the two grains back into the box.
          const std::uint32_t j = old.other[o];
          while (e < end && rows.other[e] < j) ++e;
          if (e < end && rows.other[e] == j) {
            rec[e] = old_rec[o];
            on[e] = 1;
            out[e] = old_all.out[o];  // until the next evaluation
          } else {
            lost(old_rec[o], static_cast<std::uint32_t>(k), j);
          }
        }
      }
    }
    if (transpose) build_transpose();
  }

  std::uint8_t image(std::size_t e) const { return rows.image.empty() ? no_image : rows.image[e]; }

  // Records of active contacts after the grains were re-sorted (grain order[k] now at k):
  // each moves to its pair's new row, in partner order. Rows must then be rebuilt (adopt).
  // `grain_partners`: the partners are grains too (renumbered), not walls.
  void renumber(const std::vector<std::uint32_t>& order, bool grain_partners) {
    std::vector<std::uint32_t> where(order.size());
    for (std::size_t k = 0; k < order.size(); ++k) where[order[k]] = static_cast<std::uint32_t>(k);
    struct Moved { std::uint32_t i, j; std::uint8_t image; std::uint32_t slot; };
    std::vector<Moved> moved;
    for (std::size_t k = 0; k < grains(); ++k)
      for (std::uint32_t e = rows.row[k]; e < rows.row[k + 1]; ++e)
        if (on[e])
          moved.push_back({where[k], grain_partners ? where[rows.other[e]] : rows.other[e], image(e), e});
    std::sort(moved.begin(), moved.end(), [](const Moved& a, const Moved& b) {
      return a.i != b.i ? a.i < b.i : a.j < b.j;
    });
    Candidates re;
    re.row.assign(order.size() + 1, 0);
    std::vector<Record> rr;
    std::vector<Exchange> ro;
    const bool images = !rows.image.empty();
    for (const Moved& m : moved) {
      ++re.row[m.i + 1];
      re.other.push_back(m.j);
      if (images) re.image.push_back(m.image);
      rr.push_back(rec[m.slot]);
      ro.push_back(out[m.slot]);
    }
    for (std::size_t k = 0; k < order.size(); ++k) re.row[k + 1] += re.row[k];
    rows = std::move(re);
    rec = std::move(rr);
    out = std::move(ro);
    on.assign(rec.size(), 1);
  }

  void build_transpose() {
    const std::size_t n = grains();
    col.assign(n + 1, 0);
    for (std::uint32_t j : rows.other) ++col[j + 1];
    for (std::size_t k = 0; k < n; ++k) col[k + 1] += col[k];
    col_slot.resize(slots());
    std::vector<std::uint32_t> fill(col.begin(), col.end() - 1);
    for (std::size_t k = 0; k < n; ++k)  // ascending rows: each column in a fixed order
      for (std::uint32_t e = rows.row[k]; e < rows.row[k + 1]; ++e) col_slot[fill[rows.other[e]]++] = e;
  }
};

}  // namespace dem
