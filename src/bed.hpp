// A bed of grains on disk, in the LAMMPS data format (atom_style sphere): the format of the
// benchmark bed, of the beds `deposition` writes and `impact` reads, and one that LAMMPS,
// LIGGGHTS and our own engine all read, so the same bed runs in every code.
//
//   N atoms / 1 atom types / xlo xhi / ylo yhi / zlo zhi
//   Atoms # sphere:  id type diameter density x y z [ix iy iz]
//   Velocities:      id vx vy vz wx wy wz
//
// Grains are kept sorted by id. Errors name the file and the line.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "integrator.hpp"
#include "particles.hpp"

namespace dem {

struct BedGrain {
  long id = 0;
  double diameter = 0, density = 0;
  Vec3 x = Vec3::Zero(), v = Vec3::Zero(), w = Vec3::Zero();
  double mass() const { return density * pi / 6.0 * diameter * diameter * diameter; }
};

struct Bed {
  Box box;
  std::vector<BedGrain> grains;
};

// The load bound of a bed before a run (src/integrator.hpp, scene_load_bound): its radii and
// masses, plus the walls a grain can touch at once.
inline double bed_load_bound(const Bed& bed, int walls) {
  double r0 = std::numeric_limits<double>::max(), r1 = 0, m0 = r0, m1 = 0;
  for (const BedGrain& g : bed.grains) {
    r0 = std::min(r0, 0.5 * g.diameter); r1 = std::max(r1, 0.5 * g.diameter);
    m0 = std::min(m0, g.mass()); m1 = std::max(m1, g.mass());
  }
  return bed.grains.empty() ? walls : scene_load_bound(r0, r1, m0, m1, walls);
}

inline Bed read_bed(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error("--bed = " + file.string() + ": cannot open the file");
  auto fail = [&](long line, const std::string& what) {
    throw std::runtime_error("--bed = " + file.string() + ", line " + std::to_string(line) + ": " + what);
  };
  Bed bed;
  std::string line;
  long n = -1, lineno = 0;
  enum { header, atoms, velocities, other } section = header;
  std::vector<char> seen_v;
  auto index_of = [&](long id) -> long {
    auto it = std::lower_bound(bed.grains.begin(), bed.grains.end(), id,
                               [](const BedGrain& g, long i) { return g.id < i; });
    return it != bed.grains.end() && it->id == id ? it - bed.grains.begin() : -1;
  };
  bool box[3] = {false, false, false};
  while (std::getline(in, line)) {
    ++lineno;
    if (lineno == 1) continue;  // the title line
    const std::string body = line.substr(0, line.find('#'));
    std::istringstream s(body);
    std::string first;
    if (!(s >> first)) continue;
    if (first == "Atoms") { section = atoms; continue; }
    if (first == "Velocities") {
      std::sort(bed.grains.begin(), bed.grains.end(), [](const BedGrain& a, const BedGrain& b) { return a.id < b.id; });
      for (std::size_t k = 1; k < bed.grains.size(); ++k)
        if (bed.grains[k].id == bed.grains[k - 1].id) fail(lineno, "atom id " + std::to_string(bed.grains[k].id) + " appears twice");
      seen_v.assign(bed.grains.size(), 0);
      section = velocities;
      continue;
    }
    if (std::isalpha(static_cast<unsigned char>(first[0]))) { section = other; continue; }  // Masses, Bonds, ...
    std::istringstream t(body);
    if (section == header) {
      double a, b;
      std::string w1, w2;
      if (body.find("atoms") != std::string::npos) {
        if (!(t >> n) || n < 0) fail(lineno, "cannot read the number of atoms");
      } else if (t >> a >> b >> w1 >> w2) {
        const int axis = w1 == "xlo" ? 0 : w1 == "ylo" ? 1 : w1 == "zlo" ? 2 : -1;
        if (axis >= 0) {
          if (!(std::isfinite(a) && std::isfinite(b) && b > a)) fail(lineno, "the box needs lo < hi");
          bed.box.lo[axis] = a;
          bed.box.hi[axis] = b;
          box[axis] = true;
        }
      }
    } else if (section == atoms) {
      BedGrain g;
      long type;
      if (!(t >> g.id >> type >> g.diameter >> g.density >> g.x[0] >> g.x[1] >> g.x[2]))
        fail(lineno, "expected 'id type diameter density x y z' (atom_style sphere)");
      if (!(g.diameter > 0 && std::isfinite(g.diameter) && g.density > 0 && std::isfinite(g.density) && g.x.allFinite()))
        fail(lineno, "diameter and density must be > 0 and positions finite");
      bed.grains.push_back(g);
    } else if (section == velocities) {
      long id;
      Vec3 v, w;
      if (!(t >> id >> v[0] >> v[1] >> v[2] >> w[0] >> w[1] >> w[2]))
        fail(lineno, "expected 'id vx vy vz wx wy wz'");
      const long k = index_of(id);
      if (k < 0) fail(lineno, "velocity of unknown atom " + std::to_string(id));
      if (!(v.allFinite() && w.allFinite())) fail(lineno, "velocities must be finite");
      bed.grains[k].v = v;
      bed.grains[k].w = w;
      seen_v[k] = 1;
    }
  }
  std::sort(bed.grains.begin(), bed.grains.end(), [](const BedGrain& a, const BedGrain& b) { return a.id < b.id; });
  for (std::size_t k = 1; k < bed.grains.size(); ++k)
    if (bed.grains[k].id == bed.grains[k - 1].id) fail(lineno, "atom id " + std::to_string(bed.grains[k].id) + " appears twice");
  if (n < 0) fail(lineno, "no 'N atoms' line in the header");
  if (static_cast<long>(bed.grains.size()) != n)
    fail(lineno, "the header announces " + std::to_string(n) + " atoms, the Atoms section has " +
                     std::to_string(bed.grains.size()));
  if (!(box[0] && box[1] && box[2])) fail(lineno, "the header needs xlo xhi, ylo yhi and zlo zhi");
  return bed;
}

inline void write_bed(const std::filesystem::path& file, const Bed& bed, const std::string& title) {
  std::ostringstream o;
  o << std::setprecision(17);
  o << title << "\n\n" << bed.grains.size() << " atoms\n1 atom types\n\n";
  const char* axis[3] = {"x", "y", "z"};
  for (int a = 0; a < 3; ++a)
    o << bed.box.lo[a] << " " << bed.box.hi[a] << " " << axis[a] << "lo " << axis[a] << "hi\n";
  o << "\nAtoms # sphere\n\n";
  for (const BedGrain& g : bed.grains)
    o << g.id << " 1 " << g.diameter << " " << g.density << " " << g.x[0] << " " << g.x[1] << " " << g.x[2] << " 0 0 0\n";
  o << "\nVelocities\n\n";
  for (const BedGrain& g : bed.grains)
    o << g.id << " " << g.v[0] << " " << g.v[1] << " " << g.v[2] << " " << g.w[0] << " " << g.w[1] << " " << g.w[2] << "\n";
  const std::filesystem::path tmp = file.string() + ".tmp";
  {
    std::ofstream f(tmp);
    f << o.str();
    if (!f) throw std::runtime_error("cannot write " + tmp.string());
  }
  std::filesystem::rename(tmp, file);
}

// nx x ny periodic copies side by side in x and y (the benchmark's 80k and 320k beds).
inline Bed replicate(const Bed& b, int nx, int ny) {
  Bed r;
  r.box = b.box;
  const Vec3 L = b.box.length();
  r.box.hi[0] = b.box.lo[0] + nx * L[0];
  r.box.hi[1] = b.box.lo[1] + ny * L[1];
  long max_id = 0;
  for (const auto& g : b.grains) max_id = std::max(max_id, g.id);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i)
      for (const BedGrain& g : b.grains) {
        BedGrain c = g;
        c.id = g.id + (long(j) * nx + i) * max_id;
        c.x += Vec3(i * L[0], j * L[1], 0);
        r.grains.push_back(c);
      }
  std::sort(r.grains.begin(), r.grains.end(), [](const BedGrain& a, const BedGrain& c) { return a.id < c.id; });
  return r;
}

// Grains of a bed into a simulator's particles (ids in bed order), and back.
inline void add_bed(Particles& p, const Bed& bed) {
  for (const BedGrain& g : bed.grains) p.add(g.x, 0.5 * g.diameter, g.mass(), g.v, g.w);
}
template <class Sim>
Bed bed_of(const Sim& sim, const Box& box, const std::vector<double>& density) {
  Bed b;
  b.box = box;
  const Particles& p = sim.particles;
  b.grains.resize(p.size());
  for (std::size_t k = 0; k < p.size(); ++k) {
    const std::uint32_t id = p.id[k];
    BedGrain& g = b.grains[id];
    g.id = id + 1;
    g.diameter = 2 * p.R[k];
    g.density = density[id];
    g.x = p.x[k];
    g.v = p.v[k];
    g.w = p.w[k];
  }
  return b;
}

}  // namespace dem
