// Contact kinematics, Eqs. (1)-(6).
#pragma once

#include "../models/common.hpp"

namespace dem {

// Eq. (2): velocity of grain 2 relative to grain 1 at the contact point, u_n from 1 to 2.
// A wall is grain 1 at rest: pass zero v1, w1.
inline Vec3 contact_velocity(const Vec3& u, const Vec3& v1, const Vec3& v2, const Vec3& w1,
                             const Vec3& w2, double R1, double R2) {
  return v2 - v1 + u.cross(R1 * w1 + R2 * w2);
}

inline Vec3 tangential_part(const Vec3& a, const Vec3& u) { return a - a.dot(u) * u; }

// The rotation that takes unit vector a to unit vector b about a x b, applied to t
// (Rodrigues' formula with sin and cos read off a x b and a . b: no trigonometry).
inline Vec3 rotate_with(const Vec3& a, const Vec3& b, const Vec3& t) {
  const Vec3 k = a.cross(b);
  const double c = a.dot(b);
  return c * t + k.cross(t) + (k.dot(t) / (1.0 + c)) * k;
}

// Eq. (3), one step. The spring xi_t is carried along with the contact plane: the rotation
// term (u_n x du_n/dt) x xi is integrated exactly as the rotation of the plane from u_old to
// u_new (length kept: a rotation is what the term is), split in two halves around the
// increment -v_c,t dt taken in the mid-step plane (v_c at mid-step, where velocity Verlet's
// drift puts it). The split is symmetric, hence second order. The final projection only
// removes round-off.
struct TransportedSpring {
  Vec3 overlap;    // xi_t at the end of the step
  Vec3 increment;  // the contact-motion part, seen in the new plane
};
inline TransportedSpring transport_spring(const Vec3& xi_t, const Vec3& u_old, const Vec3& u_new,
                                          const Vec3& v_c_mid, double dt) {
  const Vec3 u_mid = (u_old + u_new).normalized();
  const Vec3 inc_mid = -dt * tangential_part(v_c_mid, u_mid);
  const Vec3 half = rotate_with(u_old, u_mid, xi_t) + inc_mid;
  TransportedSpring s{rotate_with(u_mid, u_new, half), rotate_with(u_mid, u_new, inc_mid)};
  s.overlap = tangential_part(s.overlap, u_new);
  s.increment = tangential_part(s.increment, u_new);
  return s;
}

}  // namespace dem
