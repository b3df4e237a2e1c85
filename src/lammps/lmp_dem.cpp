// lmp-dem: LAMMPS (Debian's liblammps) with our force models as styles. Runs an ordinary deck:
//
//   lmp-dem -in in.deck
//   mpirun -np 4 lmp-dem -in in.deck
//
// Every model of the model list (CMakeLists.txt, DEM_MODELS) adds pair_style dem/<model> and
// fix dem/wall/<model>; computes dem/contacts, dem/atom and dem/energy read their contacts'
// energy ledgers. Every other command line option and command is LAMMPS's own.
#include <mpi.h>

#include <string>

#include "compute_dem.hpp"
#include "lammps.hpp"
#include "input.h"
#include "registered_models.hpp"  // generated: register_models(lmp)

namespace {
template <class T>
LAMMPS_NS::Compute* make_compute(LAMMPS_NS::LAMMPS* lmp, int narg, char** arg) { return new T(lmp, narg, arg); }
}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  auto* lmp = new LAMMPS_NS::LAMMPS(argc, argv, MPI_COMM_WORLD);
  dem::lmp::register_models(lmp);
  auto& computes = *lmp->modify->compute_map;
  computes["dem/contacts"] = &make_compute<dem::lmp::ComputeDemContacts>;
  computes["dem/atom"] = &make_compute<dem::lmp::ComputeDemAtom>;
  computes["dem/energy"] = &make_compute<dem::lmp::ComputeDemEnergy>;
  LAMMPS_NS::utils::logmesg(lmp, std::string("lmp-dem: pair styles ") + dem::lmp::registered_pair_styles +
                                     ", fix dem/wall/<model>, computes dem/contacts dem/atom dem/energy\n");
  lmp->input->file();
  delete lmp;
  MPI_Finalize();
  return 0;
}
