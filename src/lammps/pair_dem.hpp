// pair_style dem/<model>: a force model of models/ as a LAMMPS pair style.
//
//   pair_style dem/pournin
//   pair_coeff * * e_n 0.9 e_t 0.9 t_c 1e-4 mu 0.5 alpha 0.5 [alpha_t 0.4]
//
// The calibration is the cases' (Model::Params::calibrate on e_n, e_t, t_c, mu, alpha,
// alpha_t, every keyword optional with the cases' defaults), one set per type pair; the
// model's own checks refuse bad values with LAMMPS's one-line error. Stiffnesses are per unit
// effective mass, so one set serves every pair of grains (m_eff and the tangential mass of
// Eq. (20) come from each pair's rmass, with I = 2/5 m R^2 as fix nve/sphere uses).
//
// Neighbours: Debian's headers do not ship neigh_request.h, so the style cannot ask for
// LAMMPS's size-based granular list. It asks for the default half list with a cutoff per type
// pair of the two largest radii (init_one), i.e. the granular list's cutoff for the largest
// grains, and tests each pair's own R_i + R_j. For a monodisperse bed the two lists are the
// same; with a wide size range ours holds more non-touching pairs.
// Needs: atom_style sphere, comm_modify vel yes (ghost velocities), atom ids.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "../integrator.hpp"  // check_time_step: the same step limit as our cases
#include "contact.hpp"
#include "fix_dem_history.hpp"
#include "lammps.hpp"
#include "source.hpp"

namespace dem::lmp {

template <class Model>
class PairDem : public LAMMPS_NS::Pair, public ContactSource {
 public:
  using Params = typename Model::Params;
  using Record = ContactRecord<Model>;
  using History = FixDemHistory<Model>;
  static std::string style_name() { return std::string("dem/") + Model::name; }
  static std::string history_style() { return std::string("DEM/HISTORY/") + Model::name; }

  explicit PairDem(LAMMPS_NS::LAMMPS* lmp) : Pair(lmp) {
    single_enable = 0;
    restartinfo = 0;
    writedata = 0;
    finitecutflag = 1;
    no_virial_fdotr_compute = 1;  // tallied per pair (ev_tally_xyz), as the granular styles do
  }
  ~PairDem() override {
    if (history_ && modify->find_fix(history_id()) >= 0) modify->delete_fix(history_id());
  }

  void settings(int narg, char**) override {
    if (narg != 0)
      error->all(DEM_FLERR, "pair_style " + style_name() +
                                " takes no arguments: calibrate per type pair with pair_coeff I J e_n .. e_t .. t_c .. mu .. alpha ..");
  }

  void coeff(int narg, char** arg) override {
    const std::string where = "pair_coeff " + style_name();
    if (narg < 2) error->all(DEM_FLERR, where + ": expected I J [e_n .. e_t .. t_c .. mu .. alpha .. alpha_t ..]");
    if (narg % 2 != 0) error->all(DEM_FLERR, where + ": keyword " + arg[narg - 1] + " has no value");
    if (!allocated) allocate();
    int ilo, ihi, jlo, jhi;
    LAMMPS_NS::utils::bounds(DEM_FLERR, arg[0], 1, atom->ntypes, ilo, ihi, error);
    LAMMPS_NS::utils::bounds(DEM_FLERR, arg[1], 1, atom->ntypes, jlo, jhi, error);
    const ContactSpec spec = parse_spec(error, where, narg, arg, 2);
    const Params p = calibrate<Model>(error, where, spec);
    int count = 0;
    for (int i = ilo; i <= ihi; ++i)
      for (int j = std::max(jlo, i); j <= jhi; ++j) {
        params_[index(i, j)] = params_[index(j, i)] = p;
        specs_[index(i, j)] = specs_[index(j, i)] = spec;
        setflag[i][j] = 1;
        ++count;
      }
    if (count == 0) error->all(DEM_FLERR, where + ": no type pair in " + arg[0] + " " + arg[1]);
  }

  void init_style() override {
    const std::string where = "pair " + style_name();
    if (!atom->radius_flag || !atom->rmass_flag || !atom->omega_flag || !atom->torque_flag)
      error->all(DEM_FLERR, where + " needs atom_style sphere (radius, rmass, omega, torque)");
    if (comm->ghost_velocity == 0)
      error->all(DEM_FLERR, where + " needs ghost velocities: comm_modify vel yes");
    neighbor->request(this, instance_me);

    if (modify->find_fix(history_id()) < 0) modify->add_fix(history_id() + " all " + history_style());
    history_ = dynamic_cast<History*>(modify->fix[modify->find_fix(history_id())]);
    if (!history_) error->all(DEM_FLERR, where + ": fix " + history_id() + " is not its history");

    // The cases' step limit (src/integrator.hpp): omega dt <= 0.3 on the stiffest branch.
    for (int i = 1; i <= atom->ntypes; ++i)
      for (int j = i; j <= atom->ntypes; ++j) {
        if (!setflag[i][j]) continue;
        try {
          check_time_step(update->dt, Model::critical_time_step(params_[index(i, j)], true));
        } catch (const ParameterError& e) {
          error->all(DEM_FLERR, where + " (types " + std::to_string(i) + " " + std::to_string(j) +
                                    "): " + deck_words(e.what()));
        }
      }

    // The scene's stiffest mode (src/integrator.hpp, "Scenes"): contacts are not known yet, so
    // the load is bounded from the radii and masses present, plus three walls (a box corner).
    std::string from;
    if (const double load = atoms_load_bound(atom, world, from); load > 0) {
      for (auto& p : params_) cap_unloading_slope(p, update->dt, load);  // the paper's 2a slope
      for (int i = 1; i <= atom->ntypes; ++i)
        for (int j = i; j <= atom->ntypes; ++j) {
          if (!setflag[i][j]) continue;
          try {
            check_scene_time_step(update->dt, Model::critical_time_step(params_[index(i, j)], true, load), load, from);
          } catch (const ParameterError& e) {
            error->all(DEM_FLERR, where + " (types " + std::to_string(i) + " " + std::to_string(j) +
                                      "): " + deck_words(e.what()));
          }
        }
    }

    // Largest radius per type, for the neighbour cutoff (init_one).
    std::vector<double> mine(atom->ntypes + 1, 0.0);
    for (int i = 0; i < atom->nlocal; ++i)
      mine[atom->type[i]] = std::max(mine[atom->type[i]], atom->radius[i]);
    max_radius_.assign(atom->ntypes + 1, 0.0);
    MPI_Allreduce(mine.data(), max_radius_.data(), atom->ntypes + 1, MPI_DOUBLE, MPI_MAX, world);
  }

  void init_list(int, LAMMPS_NS::NeighList* ptr) override {
    list = ptr;
    history_->set_list(ptr);
  }

  double init_one(int i, int j) override {
    if (!setflag[i][j]) {
      // No mixing rule for calibrations: the same set for both types, or nothing.
      const ContactSpec &a = specs_[index(i, i)], &b = specs_[index(j, j)];
      const bool same = setflag[i][i] && setflag[j][j] && a.e_n == b.e_n && a.e_t == b.e_t &&
                        a.t_c == b.t_c && a.mu == b.mu && a.alpha == b.alpha &&
                        (a.alpha_t == b.alpha_t || (std::isnan(a.alpha_t) && std::isnan(b.alpha_t)));
      if (!same)
        error->all(DEM_FLERR, "pair " + style_name() + ": no pair_coeff for types " + std::to_string(i) + " " +
                                  std::to_string(j) + " (no mixing rule: give this pair, or the same calibration to both types)");
      params_[index(i, j)] = params_[index(j, i)] = params_[index(i, i)];
      specs_[index(i, j)] = specs_[index(j, i)] = a;
    }
    return max_radius_[i] + max_radius_[j];
  }

  void compute(int eflag, int vflag) override {
    ev_init(eflag, vflag);
    using LAMMPS_NS::tagint;
    double** x = atom->x;
    double** v = atom->v;
    double** omega = atom->omega;
    double** f = atom->f;
    double** torque = atom->torque;
    const double* radius = atom->radius;
    const double* rmass = atom->rmass;
    const tagint* tag = atom->tag;
    const int* type = atom->type;
    const int nlocal = atom->nlocal;
    const int newton = force->newton_pair;
    // Forces at set-up act on the current state: no spring moves (our engine's t = 0).
    const double dt = update->setupflag ? 0.0 : update->dt;
    History& H = *history_;
    auto vec = [](const double* a) { return Vec3(a[0], a[1], a[2]); };
    auto add = [](double* a, const Vec3& b) { a[0] += b.x(); a[1] += b.y(); a[2] += b.z(); };

    for (int ii = 0; ii < list->inum; ++ii) {
      const int i = list->ilist[ii];
      const int* jlist = list->firstneigh[i];
      int* slots = H.slots_of(i);
      for (int jj = 0; jj < list->numneigh[i]; ++jj) {
        const int j = jlist[jj] & NEIGHMASK;
        const Vec3 d = vec(x[j]) - vec(x[i]);
        const double rsq = d.squaredNorm(), reach = radius[i] + radius[j];
        // Grain 1 is the lower id (contact.hpp); b is grain 2.
        const bool i_first = tag[i] < tag[j];
        const int a = i_first ? i : j, b = i_first ? j : i;
        const Params& p = params_[index(type[i], type[j])];
        int& k = slots[jj];
        if (rsq >= reach * reach) {
          if (k >= 0) {  // the contact ended this step
            Record& c = H.contacts[k];
            close<Model>(p, c, -(vec(v[b]) - vec(v[a])).dot(c.u));
            if (newton || b < nlocal) H.book_closed(b, c);  // newton off: b's owner books it
            H.release(k);
            k = -1;
          }
          continue;
        }
        const double r = std::sqrt(rsq);
        const Vec3 u = (i_first ? d : Vec3(-d)) / r;  // Eq. (1), from grain 1 to grain 2
        const double overlap = reach - r;
        const bool known = k >= 0;
        if (!known) {
          k = H.new_record();
          Record& c = H.contacts[k];
          c.id1 = tag[a];
          c.id2 = tag[b];
          c.u = u;
        }
        Record& c = H.contacts[k];
        if (too_deep(c, u, overlap, std::min(radius[i], radius[j]))) through(c, overlap);
        Vec3 fb;
        if (update->setupflag && known && same_geometry(c, u, overlap, reach)) {
          fb = last_force(c);  // a run set up where the last one ended (contact.hpp)
        } else {
          const double m_eff = effective_mass(rmass[a], rmass[b]);
          const double m_t = tangential_mass(m_eff, 2.5 / rmass[a], 2.5 / rmass[b]);  // R^2/I = 5/(2m)
          fb = evaluate<Model>(p, c, u, overlap, m_eff, m_t, Side{vec(v[a]), vec(omega[a]), radius[a]},
                               Side{vec(v[b]), vec(omega[b]), radius[b]}, dt);
        }
        const Vec3 arm = -u.cross(fb);  // Eq. (17): I w' = -R u_n ^ f, both grains
        if (newton || b < nlocal) { add(f[b], fb); add(torque[b], radius[b] * arm); }
        if (newton || a < nlocal) { add(f[a], -fb); add(torque[a], radius[a] * arm); }
        if (evflag) {
          const Vec3 fi = i_first ? Vec3(-fb) : fb;
          ev_tally_xyz(i, j, nlocal, newton, 0.0, 0.0, fi.x(), fi.y(), fi.z(), -d.x(), -d.y(), -d.z());
        }
      }
    }
  }

  // --- ContactSource ------------------------------------------------------------------
  void for_each_contact(const std::function<void(const ContactRow&)>& visit) override {
    if (!history_ || !history_->ready() || !list) return;
    const LAMMPS_NS::tagint* tag = atom->tag;
    const int nlocal = atom->nlocal, newton = force->newton_pair;
    for (int ii = 0; ii < list->inum; ++ii) {
      const int i = list->ilist[ii];
      const int* slots = history_->slots_of(i);
      for (int jj = 0; jj < list->numneigh[i]; ++jj) {
        if (slots[jj] < 0) continue;
        const int j = list->firstneigh[i][jj] & NEIGHMASK;
        const int b = tag[i] < tag[j] ? j : i;
        if (!newton && b >= nlocal) continue;  // listed on both ranks: counted by b's owner
        visit(row_of<Model>(params_[index(atom->type[i], atom->type[j])], history_->contacts[slots[jj]], b));
      }
    }
  }
  void flush_closed() override {
    if (history_) history_->flush_closed();
  }
  ClosedLedger closed(int i) const override { return history_ ? history_->closed(i) : ClosedLedger{}; }

 private:
  History* history_ = nullptr;
  std::vector<Params> params_;
  std::vector<ContactSpec> specs_;
  std::vector<double> max_radius_;
  std::vector<int> setflag_data_;
  std::vector<double> cutsq_data_;
  std::vector<int*> setflag_rows_;
  std::vector<double*> cutsq_rows_;

  std::string history_id() const { return std::string("DEM_HISTORY_") + Model::name; }
  std::size_t index(int i, int j) const { return std::size_t(i) * (atom->ntypes + 1) + j; }

  void allocate() {
    const int n = atom->ntypes + 1;
    allocated = 1;
    setflag_data_.assign(n * n, 0);
    cutsq_data_.assign(n * n, 0.0);
    setflag_rows_.resize(n);
    cutsq_rows_.resize(n);
    for (int i = 0; i < n; ++i) {
      setflag_rows_[i] = setflag_data_.data() + i * n;
      cutsq_rows_[i] = cutsq_data_.data() + i * n;
    }
    setflag = setflag_rows_.data();
    cutsq = cutsq_rows_.data();
    params_.assign(n * n, Params{});
    specs_.assign(n * n, ContactSpec{});
  }

  [[noreturn]] void through(const Record& c, double overlap) {
    error->one(DEM_FLERR, "pair " + style_name() + ": at step " + std::to_string(update->ntimestep) +
                              " grains " + std::to_string(c.id1) + " and " + std::to_string(c.id2) +
                              " overlap by " + dem::fmt(overlap) +
                              " (or their normal turned by more than 45 degrees in one step): the grains go through each other (contact too soft for this impact: shorter t_c, lower speed or smaller timestep)");
  }
};

}  // namespace dem::lmp
