// Registration of one model's styles with a LAMMPS instance, before it reads a deck. Debian's
// liblammps has no PLUGIN package, but its style maps are public: a host program adds to them.
#pragma once

#include <string>

#include "fix_dem_history.hpp"
#include "fix_dem_wall.hpp"
#include "lammps.hpp"
#include "pair_dem.hpp"

namespace dem::lmp {

template <class Model>
LAMMPS_NS::Pair* make_pair(LAMMPS_NS::LAMMPS* lmp) { return new PairDem<Model>(lmp); }
template <class T>
LAMMPS_NS::Fix* make_fix(LAMMPS_NS::LAMMPS* lmp, int narg, char** arg) { return new T(lmp, narg, arg); }

// pair_style dem/<name>, fix dem/wall/<name>, and the internal history fix of the pair style.
template <class Model>
void register_model(LAMMPS_NS::LAMMPS* lmp) {
  (*lmp->force->pair_map)[PairDem<Model>::style_name()] = &make_pair<Model>;
  (*lmp->modify->fix_map)[FixDemWall<Model>::style_name()] = &make_fix<FixDemWall<Model>>;
  (*lmp->modify->fix_map)[PairDem<Model>::history_style()] = &make_fix<FixDemHistory<Model>>;
}

}  // namespace dem::lmp
