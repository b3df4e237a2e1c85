// fix dem/wall/<model>: flat walls acting on grains with the same force model as the pair style.
//
//   fix ID group dem/wall/pournin zplane 0.0 NULL e_n 0.9 t_c 1e-4 alpha 0.5
//
// {x,y,z}plane lo hi: a wall at coordinate lo facing +axis and one at hi facing -axis (NULL:
// none); the calibration keywords are the pair_coeff ones. As in our engine a wall is grain 1
// of the paper, at rest and of infinite mass: m_eff is the grain's mass (so a wall contact is
// twice as stiff as a contact between two equal grains, for the same t_c), u_n the wall's
// normal, and the tangential mass 1/m_t = 1/m + R^2/I. Each grain carries its wall contacts
// (record and ledger of ended contacts) in per-atom arrays that travel when it migrates.
#pragma once

#include <cstring>
#include <string>
#include <vector>

#include "../integrator.hpp"
#include "contact.hpp"
#include "lammps.hpp"
#include "source.hpp"

namespace dem::lmp {

template <class Model>
class FixDemWall : public LAMMPS_NS::Fix, public ContactSource {
 public:
  using Params = typename Model::Params;
  using Record = ContactRecord<Model>;
  static_assert(packable<Model>);
  static constexpr int words = int((sizeof(Record) + sizeof(double) - 1) / sizeof(double));
  static std::string style_name() { return std::string("dem/wall/") + Model::name; }

  FixDemWall(LAMMPS_NS::LAMMPS* lmp, int narg, char** arg) : Fix(lmp, narg, arg) {
    const std::string where = "fix " + style_name();
    if (narg < 6) error->all(DEM_FLERR, where + ": expected {x,y,z}plane lo hi [e_n .. e_t .. t_c .. mu .. alpha .. alpha_t ..]");
    const std::string plane = arg[3];
    if (plane == "xplane") axis_ = 0;
    else if (plane == "yplane") axis_ = 1;
    else if (plane == "zplane") axis_ = 2;
    else error->all(DEM_FLERR, where + ": unknown wall '" + plane + "': allowed xplane, yplane, zplane");
    for (int w = 0; w < 2; ++w) {
      has_[w] = std::string(arg[4 + w]) != "NULL";
      if (has_[w]) at_[w] = parse_number(error, where, w == 0 ? "lo" : "hi", arg[4 + w]);
    }
    if (!has_[0] && !has_[1]) error->all(DEM_FLERR, where + ": both walls are NULL");
    if ((narg - 6) % 2 != 0) error->all(DEM_FLERR, where + ": keyword " + arg[narg - 1] + " has no value");
    params_ = calibrate<Model>(error, where, parse_spec(error, where, narg, arg, 6));

    create_attribute = 1;
    maxexchange = 2 * (1 + words) + ClosedLedger::size;
    grow_arrays(atom->nmax);
    atom->add_callback(LAMMPS_NS::Atom::GROW);
    for (int i = 0; i < atom->nmax; ++i) set_arrays(i);
  }
  ~FixDemWall() override { atom->delete_callback(id, LAMMPS_NS::Atom::GROW); }

  int setmask() override { return LAMMPS_NS::FixConst::POST_FORCE; }

  void init() override {
    const std::string where = "fix " + style_name();
    if (!atom->radius_flag || !atom->rmass_flag || !atom->omega_flag || !atom->torque_flag)
      error->all(DEM_FLERR, where + " needs atom_style sphere (radius, rmass, omega, torque)");
    std::string from;
    if (const double load = atoms_load_bound(atom, world, from); load > 0)
      cap_unloading_slope(params_, update->dt, load);  // the paper's 2a slope, as the pair style's
    try {
      check_time_step(update->dt, Model::critical_time_step(params_, true));
    } catch (const ParameterError& e) {
      error->all(DEM_FLERR, where + ": " + deck_words(e.what()));
    }
  }
  void setup(int vflag) override { post_force(vflag); }

  void post_force(int) override {
    double** x = atom->x;
    double** v = atom->v;
    double** omega = atom->omega;
    double** f = atom->f;
    double** torque = atom->torque;
    const double* radius = atom->radius;
    const double* rmass = atom->rmass;
    const int* mask = atom->mask;
    const double dt = update->setupflag ? 0.0 : update->dt;  // set-up: no spring moves
    auto vec = [](const double* a) { return Vec3(a[0], a[1], a[2]); };
    const Side wall;  // grain 1: at rest
    for (int i = 0; i < atom->nlocal; ++i) {
      if (!(mask[i] & groupbit)) continue;
      for (int w = 0; w < 2; ++w) {
        if (!has_[w]) continue;
        Vec3 u = Vec3::Zero();
        u[axis_] = w == 0 ? 1.0 : -1.0;  // from the wall into the domain
        const double height = w == 0 ? x[i][axis_] - at_[w] : at_[w] - x[i][axis_];
        const double overlap = radius[i] - height;
        Record& c = record(i, w);
        if (overlap <= 0.0) {
          if (alive(i, w)) {
            close<Model>(params_, c, -vec(v[i]).dot(c.u));
            closed_[i].add(c);
            alive(i, w) = 0;
          }
          continue;
        }
        const bool known = alive(i, w);
        if (!known) {
          c = Record{};
          c.id1 = 0;
          c.id2 = atom->tag[i];
          c.u = u;
          alive(i, w) = 1;
        }
        if (too_deep(c, u, overlap, radius[i]))
          error->one(DEM_FLERR, "fix " + style_name() + ": grain " + std::to_string(c.id2) + " overlaps the wall by " +
                                    dem::fmt(overlap) + ": it goes through (contact too soft for this impact: shorter t_c, lower speed or smaller timestep)");
        const double m = rmass[i];
        const Vec3 fg = update->setupflag && known && same_geometry(c, u, overlap, radius[i])
                            ? last_force(c)  // a run set up where the last one ended (contact.hpp)
                            : evaluate<Model>(params_, c, u, overlap, m, tangential_mass(m, 0.0, 2.5 / m), wall,
                                              Side{vec(v[i]), vec(omega[i]), radius[i]}, dt);
        const Vec3 t = -radius[i] * u.cross(fg);
        for (int q = 0; q < 3; ++q) { f[i][q] += fg[q]; torque[i][q] += t[q]; }
      }
    }
  }

  // --- ContactSource ------------------------------------------------------------------
  void for_each_contact(const std::function<void(const ContactRow&)>& visit) override {
    for (int i = 0; i < atom->nlocal; ++i)
      for (int w = 0; w < 2; ++w)
        if (alive(i, w)) visit(row_of<Model>(params_, record(i, w), i));
  }
  ClosedLedger closed(int i) const override { return closed_[i]; }

  // --- per-atom arrays ------------------------------------------------------------------
  void grow_arrays(int nmax) override {
    records_.resize(2 * std::size_t(nmax));
    alive_.resize(2 * std::size_t(nmax), 0);
    closed_.resize(nmax);
  }
  void copy_arrays(int i, int j, int) override {
    for (int w = 0; w < 2; ++w) { record(j, w) = record(i, w); alive(j, w) = alive(i, w); }
    closed_[j] = closed_[i];
  }
  void set_arrays(int i) override {
    alive(i, 0) = alive(i, 1) = 0;
    closed_[i] = ClosedLedger{};
  }
  int pack_exchange(int i, double* buf) override {
    int m = 0;
    for (int w = 0; w < 2; ++w) {
      buf[m++] = alive(i, w);
      std::memcpy(buf + m, &record(i, w), sizeof(Record));
      m += words;
    }
    std::memcpy(buf + m, closed_[i].data(), sizeof(ClosedLedger));
    return m + ClosedLedger::size;
  }
  int unpack_exchange(int n, double* buf) override {
    int m = 0;
    for (int w = 0; w < 2; ++w) {
      alive(n, w) = buf[m++] != 0.0;
      std::memcpy(static_cast<void*>(&record(n, w)), buf + m, sizeof(Record));
      m += words;
    }
    std::memcpy(closed_[n].data(), buf + m, sizeof(ClosedLedger));
    return m + ClosedLedger::size;
  }
  double memory_usage() override {
    return double(records_.capacity() * (sizeof(Record) + 1) + closed_.capacity() * sizeof(ClosedLedger));
  }

 private:
  Params params_;
  int axis_ = 2;
  bool has_[2] = {false, false};
  double at_[2] = {0.0, 0.0};
  std::vector<Record> records_;
  std::vector<char> alive_;
  std::vector<ClosedLedger> closed_;

  Record& record(int i, int w) { return records_[2 * std::size_t(i) + w]; }
  const Record& record(int i, int w) const { return records_[2 * std::size_t(i) + w]; }
  char& alive(int i, int w) { return alive_[2 * std::size_t(i) + w]; }
  char alive(int i, int w) const { return alive_[2 * std::size_t(i) + w]; }
};

}  // namespace dem::lmp
