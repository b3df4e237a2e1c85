// The tangential force of a scalar hysteretic law, in 3D. The paper writes its tangential
// laws on the scalar pair (|phi_t|, |xi_t|) with the force along u_t = xi_t/|xi_t| (Eq. 14,
// and Sec. V: "(phi, xi) either for (phi_n, xi_n) or (||phi||, xi)"). Three decisions the
// paper leaves open are taken here, once, for every scalar law (README, "Tangential springs"):
//  1. Coulomb sliding (Eq. 8): the force is capped at mu phi_n and the spring is cut back to
//     the point of the virgin loading line that carries the capped force; the law restarts
//     there. The cut displacement is slip; its work is dissipated by friction.
//  2. A spring that carries no force with a non-zero length (Walton's plastic offset) slips
//     to zero length: unlike the normal direction, nothing keeps the surfaces apart.
//  3. A spring that passes through zero length within a step (xi_t reverses direction) first
//     unloads to zero, then loads anew in the new direction.
// The law's ledger counts the work of the force actually applied.
#pragma once

#include "common.hpp"

namespace dem {

template <class Law>
struct ScalarTangential {
  using State = typename Law::State;
  using Coeffs = typename Law::Coeffs;

  DEM_HOT static Vec3 force(const Coeffs& c, State& s, TangentialGeometry& g, double limit) {
    const Vec3 old = g.overlap - g.increment;
    if (dot(old, g.overlap) < 0.0) {  // decision 3
      Law::advance(c, s, 0.0);
      Law::restart_at(c, s, 0.0);
    }
    const double len = std::sqrt(norm2(g.overlap));
    constexpr bool books = requires { s.ledger; };
    Ledger before;
    double f_before = 0, len_before = 0;
    if constexpr (books) {
      before = s.ledger;
      f_before = s.phi;
      len_before = s.xi;
    }
    double f = Law::advance(c, s, len);
    if (f > limit) {  // decision 1
      if constexpr (books) {
        s.ledger = before;
        s.ledger.add(0.5 * (f_before + limit) * (len - len_before), len > len_before);
      }
      const double cut = limit / c.k1;
      Law::restart_at(c, s, cut);
      s.branch = Branch::sliding;
      const Vec3 dir = g.overlap / len;  // len > 0: both laws give no force at zero length
      g.overlap = cut * dir;
      return limit * dir;
    }
    if (f <= 0.0 && len > 0.0) {  // decision 2
      Law::restart_at(c, s, 0.0);
      g.overlap.setZero();
      return Vec3::Zero();
    }
    return len > 0.0 ? Vec3(f / len * g.overlap) : Vec3::Zero();
  }
};

}  // namespace dem
