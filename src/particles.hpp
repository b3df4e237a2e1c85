// Spheres and walls: plain arrays the simulator loops over.
#pragma once

#include <cstddef>
#include <cstdint>
#include <type_traits>
#include <vector>

#include "../models/common.hpp"

namespace dem {

// Structure of arrays: the loops touch only what they need. Grains may be re-sorted in memory
// (along a space-filling curve, for cache locality): `id` is the grain's name, which never
// changes; its index k is where it is stored now (Simulator::index_of maps one to the other).
struct Particles {
  std::vector<Vec3> x, v, w;  // position, velocity, spin (omega)
  std::vector<Vec3> f, t;     // force and torque of the current step
  std::vector<double> R, m, I;
  std::vector<double> inv_m, inv_I;  // 1/m, 1/I: the kicks multiply
  std::vector<std::uint32_t> id;
  // Filled by the simulator when a scene or a model asks for them.
  std::vector<Vec3> v_mean, w_mean;  // mean velocity over the last kick (energy ledger)
  std::vector<Vec3> v_rate, w_rate;  // velocity estimate at the time forces are evaluated
  std::vector<Vec3> x_build;         // positions at the last neighbour-list build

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
    inv_m.push_back(1.0 / mass);
    inv_I.push_back(1.0 / I.back());
    id.push_back(static_cast<std::uint32_t>(x.size() - 1));
    return x.size() - 1;
  }

  // Grain `order[k]` moves to index k, with everything it carries.
  void permute(const std::vector<std::uint32_t>& order) {
    auto apply = [&](auto& a) {
      if (a.size() != order.size()) return;  // an array this scene does not fill
      std::remove_reference_t<decltype(a)> b(a.size());
      for (std::size_t k = 0; k < order.size(); ++k) b[k] = a[order[k]];
      a.swap(b);
    };
    apply(x); apply(v); apply(w); apply(f); apply(t); apply(R); apply(m); apply(I);
    apply(inv_m); apply(inv_I); apply(id); apply(v_mean); apply(w_mean); apply(v_rate);
    apply(w_rate); apply(x_build);
  }
};

// An infinite plane of infinite mass: a point on it and the unit normal pointing to the side
// where the grains are. `half_size` only sizes the patch drawn in the output.
struct Wall {
  Vec3 point = Vec3::Zero();
  Vec3 normal = Vec3::UnitZ();
  double half_size = 1.0;
};

// The simulation box. Along a periodic axis (a scene trait) [lo, hi) is the period: a grain
// leaving at hi comes back at lo, and contacts act across the boundary. Along the other axes
// it only bounds the neighbour grid and is recomputed from the grains.
struct Box {
  Vec3 lo = Vec3::Zero(), hi = Vec3::Zero();
  Vec3 length() const { return hi - lo; }
};

// Periodic images of a partner grain: code (sx+1) + 3 (sy+1) + 9 (sz+1), sx, sy, sz in
// {-1, 0, 1}; code 13 is the grain itself.
inline constexpr std::uint8_t no_image = 13;
inline Vec3 image_shift(std::uint8_t code, const Vec3& L) {
  return Vec3((code % 3 - 1) * L.x(), (code / 3 % 3 - 1) * L.y(), (code / 9 - 1) * L.z());
}

}  // namespace dem
