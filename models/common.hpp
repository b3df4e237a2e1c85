// What every force model shares, and all a model may depend on: the contact geometry the
// engine hands over (Eqs. 1-6 already evaluated), the user-level calibration targets, the
// per-direction energy ledger, and the parameter error. Nothing here knows about particles,
// neighbour lists or integrators, so a model header can be dropped into another engine.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>  // cross products

#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <string>

// The force laws and the kinematics run inside the contact loop, once per contact and step:
// inlined, their vectors stay in registers (a call passes them through memory).
#if defined(__GNUC__)
#define DEM_HOT [[gnu::always_inline]] inline
#else
#define DEM_HOT inline
#endif

namespace dem {

using Vec3 = Eigen::Vector3d;
inline constexpr double pi = std::numbers::pi;

// Arithmetic whose rounding the source fixes (README, "Rounding fixed by the source"). The
// build turns the compiler's own contraction of a*b + c off (-ffp-contract=off), so each fused
// multiply-add is one written here, and every copy of a formula (each template instance, each
// of a value's uses) rounds alike: the bitwise tests across thread counts and neighbour
// policies rest on that. The hot loop's 3-vector arithmetic goes through these, as plain
// scalar code (the build also turns Eigen's own SIMD off: it packs a 3-vector as two lanes and
// one, and the shuffles between them cost more than they save).
DEM_HOT double mul_add(double a, double b, double c) {  // a b + c, rounded once where the CPU can
#if defined(__FMA__)
  return __builtin_fma(a, b, c);
#else
  return a * b + c;
#endif
}
DEM_HOT Vec3 mul_add(double a, const Vec3& b, const Vec3& c) {  // a b + c
  return {mul_add(a, b.x(), c.x()), mul_add(a, b.y(), c.y()), mul_add(a, b.z(), c.z())};
}
DEM_HOT double dot(const Vec3& a, const Vec3& b) {
  return mul_add(a.x(), b.x(), mul_add(a.y(), b.y(), a.z() * b.z()));
}
DEM_HOT double norm2(const Vec3& a) { return dot(a, a); }
DEM_HOT Vec3 cross_add(const Vec3& a, const Vec3& b, const Vec3& c) {  // a x b + c
  return {mul_add(a.y(), b.z(), mul_add(-a.z(), b.y(), c.x())),
          mul_add(a.z(), b.x(), mul_add(-a.x(), b.z(), c.y())),
          mul_add(a.x(), b.y(), mul_add(-a.y(), b.x(), c.z()))};
}
DEM_HOT Vec3 cross(const Vec3& a, const Vec3& b) {
  return {mul_add(a.y(), b.z(), -(a.z() * b.y())), mul_add(a.z(), b.x(), -(a.x() * b.z())),
          mul_add(a.x(), b.y(), -(a.y() * b.x()))};
}

// Normal part of a contact, seen by a model. "Effective mass" is the paper's m_eff
// (1/m_eff = 1/m1 + 1/m2; a wall contact uses the grain's own mass).
struct NormalGeometry {
  double overlap = 0;  // xi_n > 0 while the grains overlap
  double rate = 0;     // d(xi_n)/dt, Eq. (5); only filled for models with needs_rate
  double m_eff = 0;
};

// Tangential part. `overlap` is xi_t after the engine transported it with the contact plane
// (Eq. 3); a model may shorten it when the contact slides. `increment` is the change this
// step from the contact motion alone (-v_c,t dt), so overlap - increment is the old spring
// seen in the new plane.
struct TangentialGeometry {
  Vec3 overlap = Vec3::Zero();
  Vec3 increment = Vec3::Zero();
  Vec3 rate = Vec3::Zero();  // d(xi_t)/dt = -v_c,t, Eq. (6); only for models with needs_rate
  double m_t = 0;  // tangential effective mass: 1/m_t = 1/m_eff + R1^2/I1 + R2^2/I2 (Eq. 20)
};

// What the viscoelastic normal force does where Eq. (10) turns tensile (the last 2 % of a
// contact at e_n = 0.9): keep it (Eq. 22 relies on it), clamp it at zero with Eq. (22)'s
// coefficients (LAMMPS's limit_damping; e_n then comes out higher: 0.90203 for 0.9), or clamp it
// with coefficients recalibrated so that the clamped contact restitutes e_n over a force of
// duration t_c (models/viscoelastic.hpp). The other laws are never tensile.
enum class Tensile : int { keep = 0, clamp = 1, clamp_calibrated = 2 };

// The calibration targets a user gives (Sec. III): restitution, contact duration, friction,
// and the paper's alpha (Eq. 29) for its own model. Models take what they need.
struct ContactSpec {
  double e_n = 0.9;
  double e_t = 0.9;
  double t_c = 1e-4;
  double mu = 0.5;     // +inf: sticky contact, no Coulomb limit (the assumption of Sec. III)
  double alpha = 0.5;  // k(2b)/k(1), normal direction
  double alpha_t = std::numeric_limits<double>::quiet_NaN();  // tangential; NaN: same as alpha
  Tensile tensile = Tensile::keep;  // viscoelastic only
};

// The state of a law that needs none (the viscoelastic force without its bookkeeping).
struct NoState {};

// Models may keep their bookkeeping (energy ledger, counters) optional: Model::bookkeeping
// says whether this variant keeps it, Model::variant<bool> names the other one.
template <class Model>
constexpr bool keeps_books() {
  if constexpr (requires { Model::bookkeeping; }) return Model::bookkeeping; else return true;
}

// Force-overlap branches, for output and tests (Fig. 2).
enum class Branch : int {
  none = 0,
  loading = 1,        // (1): first loading, slope k(1)
  unloading = 2,      // (2a)
  final_elastic = 3,  // (2b): slope k(2b) = alpha k(1), ends at the origin
  reloading = 4,      // (3)
  force_free = 5,     // Walton: unloaded below the plastic overlap, no force
  sliding = 6,        // tangential force on the Coulomb limit
};
inline constexpr const char* branch_legend =
    "0 none, 1 loading, 2 unloading (2a), 3 final elastic (2b), 4 reloading (3), "
    "5 force free, 6 sliding";

// Work of one force component along its own overlap, split by phase as the paper does
// (Sec. VI: "work of the contact force in all loading and reloading phases").
// `stored` is what the contact would give back if it unloaded now; so
// dissipated = in - returned - stored at any instant, and = in - returned once it is over.
struct Ledger {
  double work_in = 0;
  double work_returned = 0;
  double stored = 0;
  void add(double dw, bool loading) {
    if (loading) work_in += dw; else work_returned -= dw;
  }
  double dissipated() const { return work_in - work_returned - stored; }
};

struct ParameterError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

inline std::string fmt(double x) {
  std::ostringstream s;
  s.precision(6);
  s << x;
  return s.str();
}

// One-line message naming the option and its allowed range.
inline void require(bool ok, const char* option, double value, const std::string& range) {
  if (ok) return;
  std::ostringstream s;
  s.precision(10);
  s << option << " = " << value << " is out of range: allowed " << range;
  throw ParameterError(s.str());
}

inline void validate_common(const ContactSpec& s, bool tangential) {
  require(std::isfinite(s.e_n) && s.e_n > 0 && s.e_n <= 1, "--e-n", s.e_n, "0 < e_n <= 1");
  if (tangential)
    require(std::isfinite(s.e_t) && s.e_t > 0 && s.e_t <= 1, "--e-t", s.e_t, "0 < e_t <= 1");
  // Stiffnesses go as 1/t_c^2: keep them finite.
  require(std::isfinite(s.t_c) && s.t_c > 1e-150 && s.t_c < 1e150, "--t-c", s.t_c,
          "0 < t_c (seconds, 1e-150 < t_c < 1e150)");
  require(!std::isnan(s.mu) && s.mu >= 0, "--mu", s.mu, "mu >= 0 (inf for a sticky contact)");
}

// Coulomb limit of Eq. (8). A tensile normal force (the viscoelastic dashpot near the end of
// a contact) carries no friction; mu = inf means no limit at all.
inline double coulomb_limit(double mu, double normal_force) {
  if (std::isinf(mu)) return std::numeric_limits<double>::infinity();
  return mu * std::max(normal_force, 0.0);
}

// Effective masses of Eqs. (19)-(20).
inline double effective_mass(double m1, double m2) { return 1.0 / (1.0 / m1 + 1.0 / m2); }
inline double tangential_mass(double m_eff, double R1sq_over_I1, double R2sq_over_I2) {
  return 1.0 / (1.0 / m_eff + R1sq_over_I1 + R2sq_over_I2);
}

}  // namespace dem
