// Contact kinematics, Eqs. (1)-(6).
#pragma once

#include "../models/common.hpp"

namespace dem {

// Eq. (2): velocity of grain 2 relative to grain 1 at the contact point, u_n from 1 to 2.
// A wall is grain 1 at rest: pass zero v1, w1.
DEM_HOT Vec3 contact_velocity(const Vec3& u, const Vec3& v1, const Vec3& v2, const Vec3& w1,
                             const Vec3& w2, double R1, double R2) {
  return cross_add(u, mul_add(R1, w1, R2 * w2), v2 - v1);
}

DEM_HOT Vec3 tangential_part(const Vec3& a, const Vec3& u) { return mul_add(-dot(a, u), u, a); }

// The rotation that takes unit vector a to unit vector b about a x b, applied to t
// (Rodrigues' formula with sin and cos read off a x b and a . b: no trigonometry).
inline Vec3 rotate_with(const Vec3& a, const Vec3& b, const Vec3& t) {
  const Vec3 k = a.cross(b);
  const double c = a.dot(b);
  return c * t + k.cross(t) + (k.dot(t) / (1.0 + c)) * k;
}

// Eq. (3), one step. The spring xi_t is carried along with the contact plane: the rotation
// term (u_n x du_n/dt) x xi is integrated exactly as the rotation of the plane from u_old to
// u_new (length kept: a rotation is what the term is), and the increment -v_c,t dt is taken
// in the mid-step plane with the mid-step velocities (the ones the drift used), then carried
// to the new plane. That is the symmetric split "half rotation, increment, half rotation"
// (second order), written with one rotation: the two half rotations about the same axis make
// the whole one, and carrying the increment, which lies in the mid-step plane, by the second
// half rotation or by projecting it on the new plane differs by O(angle^2 |increment|), a
// third-order term per step.
//
// With m = u_old + u_new (normal to the mid-step plane, |m|^2 = 2 (1 + u_old.u_new)), the
// minimal rotation taking u_old to u_new maps a vector t normal to u_old to
//   t - 2 (t.u_new) / |m|^2  m
// (Rodrigues' formula for t normal to the first vector; rotate_with is the general one), so
// the whole transport needs one division and no square root. The final projection only
// removes round-off.
struct TransportedSpring {
  Vec3 overlap;    // xi_t at the end of the step
  Vec3 increment;  // the contact-motion part, seen in the new plane
};
DEM_HOT TransportedSpring transport_spring(const Vec3& xi_t, const Vec3& u_old, const Vec3& u_new,
                                          const Vec3& v_c_mid, double dt) {
  const Vec3 m = u_old + u_new;
  const double two_over_m2 = 2.0 / norm2(m);
  const Vec3 rotated = mul_add(-(two_over_m2 * dot(xi_t, u_new)), m, xi_t);
  const Vec3 inc_mid = -dt * mul_add(-(0.5 * two_over_m2 * dot(v_c_mid, m)), m, v_c_mid);
  const Vec3 inc = tangential_part(inc_mid, u_new);
  return {tangential_part(rotated + inc, u_new), inc};
}

// The deepest overlap a contact may reach, as a fraction of the smaller radius, before the run
// stops (Simulator::check_contact, the LAMMPS adapter's too_deep; issue 8 asks for a clear stop
// at 20 %). Why there: the laws treat contacts as small overlaps of rigid spheres; at 0.2 R the
// lever arm R of Eq. (17) is already 10 % off the true R - xi/2, and a linear contact
// calibrated for t_c reaches it only at speeds 20 times those giving the 1 % overlaps
// soft-sphere DEM is meant for: a contact far too soft for the impact, whose results would not
// mean what they say.
inline constexpr double deepest_overlap = 0.2;

}  // namespace dem
