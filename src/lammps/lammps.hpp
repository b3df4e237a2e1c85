// The LAMMPS headers, as Debian's liblammps-dev (29 Sep 2021) ships them, and what every style
// of the adapter shares: keyword parsing of the calibration, one-line errors.
//
// Those headers were written against fmt 7/8: Debian 12 has fmt 9, which dropped
// fmt::make_args_checked. The shim below only lets the headers compile. The library carries its
// own fmt (namespace fmt::v7_lmp), so no formatted-error template of LAMMPS may be instantiated
// here (it would need the library's fmt): we build every message as a std::string and call the
// std::string overloads (Error::all, Error::one, utils::logmesg).
#pragma once

#include <fmt/format.h>
#if FMT_VERSION >= 90000
namespace fmt {
template <typename... Args, typename S>
inline auto make_args_checked(const S&, const Args&... args) {
  return fmt::make_format_args(args...);
}
}  // namespace fmt
#endif

#include "atom.h"
#include "comm.h"
#include "compute.h"
#include "domain.h"
#include "error.h"
#include "fix.h"
#include "force.h"
#include "lammps.h"
#include "modify.h"
#include "neigh_list.h"
#include "neighbor.h"
#include "pair.h"
#include "update.h"
#include "utils.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <regex>
#include <string>

#include "../../models/common.hpp"
#include "../integrator.hpp"

// Short file names in LAMMPS's "ERROR: ... (file:line)". Messages are always std::string: a
// string literal would pick LAMMPS's fmt template overload of Error::all (see above).
#define DEM_FLERR __FILE_NAME__, __LINE__

namespace dem::lmp {

// The models name their parameters as our command-line options ("--alpha-t"); a deck names them
// as pair_coeff keywords ("alpha_t"). Same message otherwise.
// The scene's load bound of the atoms present (src/integrator.hpp, scene_load_bound): their
// radii and masses over all ranks, and three walls (a box corner); 0 without atoms. `from`
// says what it was made of, for the error message.
inline double atoms_load_bound(LAMMPS_NS::Atom* atom, MPI_Comm world, std::string& from) {
  double lo[2] = {std::numeric_limits<double>::max(), std::numeric_limits<double>::max()}, hi[2] = {0, 0}, glo[2], ghi[2];
  for (int i = 0; i < atom->nlocal; ++i) {
    lo[0] = std::min(lo[0], atom->radius[i]); hi[0] = std::max(hi[0], atom->radius[i]);
    lo[1] = std::min(lo[1], atom->rmass[i]); hi[1] = std::max(hi[1], atom->rmass[i]);
  }
  MPI_Allreduce(lo, glo, 2, MPI_DOUBLE, MPI_MIN, world);
  MPI_Allreduce(hi, ghi, 2, MPI_DOUBLE, MPI_MAX, world);
  if (!(ghi[0] > 0)) return 0.0;
  from = std::to_string(contacts_bound(glo[0], ghi[0])) + " neighbours (radii " + fmt(glo[0]) + " .. " + fmt(ghi[0]) +
         " m) and 3 walls";
  return scene_load_bound(glo[0], ghi[0], glo[1], ghi[1], 3);
}

inline std::string deck_words(const std::string& message) {
  static const std::regex two("--([a-z]+)-([a-z]+)"), one("--([a-z]+)");
  std::string s = std::regex_replace(message, two, "$1_$2");
  s = std::regex_replace(s, one, "$1");
  return std::regex_replace(s, std::regex("\\bdt = "), "timestep = ");
}

inline double parse_number(LAMMPS_NS::Error* error, const std::string& where, const std::string& key,
                           const char* text) {
  errno = 0;
  char* end = nullptr;
  const double x = std::strtod(text, &end);  // accepts "inf" (mu: a sticky contact)
  if (end == text || *end != '\0' || errno == ERANGE)
    error->all(DEM_FLERR, where + ": " + key + " = '" + text + "' is not a number");
  return x;
}

// "e_n 0.9 e_t 0.5 t_c 1e-4 mu 0.5 alpha 0.5 alpha_t 0.4" from arg[first] on; every keyword
// optional (the cases' defaults), unknown ones refused by name.
inline ContactSpec parse_spec(LAMMPS_NS::Error* error, const std::string& where, int narg, char** arg,
                              int first) {
  ContactSpec s;
  const std::string allowed = "allowed e_n, e_t, t_c, mu, alpha, alpha_t";
  for (int k = first; k < narg; k += 2) {
    const std::string key = arg[k];
    if (k + 1 >= narg) error->all(DEM_FLERR, where + ": keyword " + key + " has no value");
    const double x = parse_number(error, where, key, arg[k + 1]);
    if (key == "e_n") s.e_n = x;
    else if (key == "e_t") s.e_t = x;
    else if (key == "t_c") s.t_c = x;
    else if (key == "mu") s.mu = x;
    else if (key == "alpha") s.alpha = x;
    else if (key == "alpha_t") s.alpha_t = x;
    else error->all(DEM_FLERR, where + ": unknown keyword '" + key + "': " + allowed);
  }
  return s;
}

// The model's own validation, reported as LAMMPS reports a bad command: one line, all ranks.
template <class Model>
typename Model::Params calibrate(LAMMPS_NS::Error* error, const std::string& where,
                                 const ContactSpec& s) {
  try {
    return Model::Params::calibrate(s, true);
  } catch (const ParameterError& e) {
    error->all(DEM_FLERR, where + ": " + deck_words(e.what()));
  }
}

}  // namespace dem::lmp
