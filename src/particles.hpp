// Spheres and walls: plain arrays the simulator loops over.
#pragma once

#include <cstddef>
#include <vector>

#include "../models/common.hpp"

namespace dem {

// Structure of arrays: the loops touch only what they need.
struct Particles {
  std::vector<Vec3> x, v, w;  // position, velocity, spin (omega)
  std::vector<Vec3> f, t;     // force and torque of the current step
  std::vector<double> R, m, I;
  // Filled by the simulator when a scene or a model asks for them.
  std::vector<Vec3> v_old, w_old;    // velocity before the last half kick (energy ledger)
  std::vector<Vec3> v_rate, w_rate;  // velocity estimate at the time forces are evaluated

  std::size_t size() const { return x.size(); }

  // A solid sphere by default: I = 2/5 m R^2.
  std::size_t add(const Vec3& pos, double radius, double mass, const Vec3& vel = Vec3::Zero(),
                  const Vec3& spin = Vec3::Zero(), double inertia = -1.0) {
    x.push_back(pos);
    v.push_back(vel);
    w.push_back(spin);
    f.push_back(Vec3::Zero());
    t.push_back(Vec3::Zero());
    R.push_back(radius);
    m.push_back(mass);
    I.push_back(inertia > 0 ? inertia : 0.4 * mass * radius * radius);
    return x.size() - 1;
  }
};

// An infinite plane of infinite mass: a point on it and the unit normal pointing to the side
// where the grains are. `half_size` only sizes the patch drawn in the output.
struct Wall {
  Vec3 point = Vec3::Zero();
  Vec3 normal = Vec3::UnitZ();
  double half_size = 1.0;
};

}  // namespace dem
