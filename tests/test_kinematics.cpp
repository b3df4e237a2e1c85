// Contact kinematics, Eqs. (1)-(6) (src/kinematics.hpp).
#define BOOST_TEST_MODULE kinematics
#include <boost/test/unit_test.hpp>

#include <map>
#include <random>

#include "models/viscoelastic.hpp"
#include "models/walton.hpp"
#include "src/kinematics.hpp"
#include "src/simulator.hpp"

using namespace dem;

// Eq. (2): the velocity of grain 2's surface relative to grain 1's at the contact point C,
// C = x1 + R1 u_n = x2 - R2 u_n. Grain i's surface moves there at v_i + w_i x (C - x_i).
BOOST_AUTO_TEST_CASE(contact_velocity_is_surface_velocity_difference) {
  const Vec3 u = Vec3(1, 2, -0.5).normalized(), v1(0.1, -0.2, 0.3), v2(-0.4, 0.1, 0.2);
  const Vec3 w1(3, -1, 2), w2(-2, 5, 1);
  const double R1 = 0.02, R2 = 0.035;
  const Vec3 s1 = v1 + w1.cross(R1 * u), s2 = v2 + w2.cross(-R2 * u);
  BOOST_CHECK_SMALL((contact_velocity(u, v1, v2, w1, w2, R1, R2) - (s2 - s1)).norm(), 1e-15);
}

BOOST_AUTO_TEST_CASE(rotation_takes_a_to_b) {
  const Vec3 a = Vec3(1, 0.3, -0.2).normalized(), b = Vec3(0.8, 0.5, 0.1).normalized();
  BOOST_CHECK_SMALL((rotate_with(a, b, a) - b).norm(), 1e-15);
  const Vec3 t(0.3, -1, 2);
  BOOST_CHECK_CLOSE_FRACTION(rotate_with(a, b, t).norm(), t.norm(), 1e-14);
  const Vec3 axis = a.cross(b);  // the axis is left alone
  BOOST_CHECK_SMALL((rotate_with(a, b, axis) - axis).norm(), 1e-15);
}

// Eq. (3) under a rigid rotation of a touching pair about an axis normal to the line of
// centres: the grains do not move relative to each other at C (v_c = 0), so the spring must
// only turn with the contact plane, keeping its length: after a quarter turn in 1000 steps it
// is the initial spring turned by a quarter turn, to round-off (1e-12 per step).
BOOST_AUTO_TEST_CASE(spring_follows_a_rigid_rotation) {
  const double R = 0.01, W = 50.0, dt = (0.5 * pi / W) / 1000;  // quarter turn in 1000 steps
  const Vec3 axis = Vec3(0.2, -0.3, 1).normalized();
  const Vec3 d0 = Vec3(1, 0, 0).cross(axis).normalized() * 2 * R;  // centre 1 -> centre 2
  auto rot = [&](double angle, const Vec3& x) { return Eigen::AngleAxisd(angle, axis) * x; };
  const Vec3 spring0 = 1e-6 * (axis - axis.dot(d0.normalized()) * d0.normalized()).normalized() +
                       2e-6 * axis.cross(d0).normalized();
  Vec3 spring = spring0;
  for (int k = 0; k < 1000; ++k) {
    const Vec3 u_old = rot(W * k * dt, d0).normalized(), u_new = rot(W * (k + 1) * dt, d0).normalized();
    const Vec3 d_mid = rot(W * (k + 0.5) * dt, d0);
    // Rigid motion: v_i = W x (x_i - centre), w_i = W; the pair's centre is at rest.
    const Vec3 om = W * axis, v1 = om.cross(-0.5 * d_mid), v2 = om.cross(0.5 * d_mid);
    const Vec3 vc = contact_velocity(d_mid.normalized(), v1, v2, om, om, R, R);
    BOOST_REQUIRE_SMALL(vc.norm(), 1e-13);
    spring = transport_spring(spring, u_old, u_new, vc, dt).overlap;
  }
  BOOST_CHECK_SMALL((spring - rot(0.5 * pi, spring0)).norm(), 1e3 * 1e-12 * spring0.norm());
  BOOST_CHECK_CLOSE_FRACTION(spring.norm(), spring0.norm(), 1e-12);
}

// Eq. (3) has the rotation u_n x du_n/dt only, which is normal to u_n: the spring turns with
// the part of the pair's rotation normal to the line of centres, not with a twist about it
// (README, "Eq. (3) and twisting"). A touching pair rotating rigidly at Omega about an oblique
// axis (v_c = 0, equal radii): u_n precesses about Omega, and Eq. (3) turns xi_t at
// u_n x u_n' = Omega - (Omega.u_n) u_n. In the frame turning with the pair, u_n is fixed and the
// spring turns at -(Omega.u_n) about it, so after a time t
//   xi_t(t) = R_Omega(Omega t) R_u0(-(Omega.u0) t) xi_t(0).
// A transport that also followed the twist (as Yade's) would give R_Omega(Omega t) xi_t(0); one
// that did nothing, xi_t(0).
BOOST_AUTO_TEST_CASE(twist_about_the_normal_does_not_turn_the_spring) {
  const double R = 0.01, W = 40.0, T = 0.05;  // two radians about the axis
  const int n = 2000;
  const double dt = T / n;
  const Vec3 axis = Vec3(0.3, 0.4, 1).normalized(), om = W * axis;
  const Vec3 u0 = Vec3(1, 0.2, 0.5).normalized();  // Omega.u0 != 0: a twist component
  auto rot = [&](const Vec3& ax, double angle, const Vec3& x) { return Eigen::AngleAxisd(angle, ax) * x; };
  const Vec3 spring0 = 1e-6 * u0.cross(Vec3(0, 1, 0)).normalized();
  Vec3 spring = spring0;
  for (int k = 0; k < n; ++k) {
    const Vec3 u_old = rot(axis, W * k * dt, u0), u_new = rot(axis, W * (k + 1) * dt, u0);
    const Vec3 u_mid = rot(axis, W * (k + 0.5) * dt, u0);
    const Vec3 v1 = om.cross(-R * u_mid), v2 = om.cross(R * u_mid);  // centres at -R u, +R u
    const Vec3 vc = contact_velocity(u_mid, v1, v2, om, om, R, R);
    BOOST_REQUIRE_SMALL(vc.norm(), 1e-13);
    spring = transport_spring(spring, u_old, u_new, vc, dt).overlap;
  }
  const Vec3 exact = rot(axis, W * T, rot(u0, -W * axis.dot(u0) * T, spring0));
  // The midpoint split is second order: error ~ (W dt)^2 W T |xi| / 12 = 1.7e-7 |xi| here
  // (observed 6e-8 |xi|).
  BOOST_CHECK_SMALL((spring - exact).norm(), 3e-7 * spring0.norm());
  BOOST_CHECK_GT((spring - rot(axis, W * T, spring0)).norm(), 0.5 * spring0.norm());  // not the twist
  BOOST_CHECK_CLOSE_FRACTION(spring.norm(), spring0.norm(), 1e-11);  // rotations: round-off only
}

// Eq. (6): with u_n fixed, the spring is minus the time integral of the tangential v_c.
BOOST_AUTO_TEST_CASE(spring_integrates_the_tangential_velocity) {
  const Vec3 u = Vec3::UnitZ();
  Vec3 spring = Vec3::Zero();
  const Vec3 vc(0.3, -0.1, 0.7);  // the normal part does not enter xi_t
  for (int k = 0; k < 10; ++k) spring = transport_spring(spring, u, u, vc, 1e-3).overlap;
  BOOST_CHECK_SMALL((spring - Vec3(-3e-3, 1e-3, 0)).norm(), 1e-15);
}

// A contact that already overlaps at t = 0: the forces at t = 0 are evaluated before anything
// moves, so they must not advance the spring; after one step it holds -v_c,t dt.
BOOST_AUTO_TEST_CASE(spring_of_an_initial_overlap_starts_at_zero) {
  struct Scene : SceneTraits {};
  ContactSpec spec;
  spec.mu = std::numeric_limits<double>::infinity();
  Simulator<Walton, Scene> sim(Walton::Params::calibrate(spec), 1e-7);
  const double R = 0.01;
  sim.particles.add(Vec3::Zero(), R, 0.01);
  sim.particles.add(Vec3(1.999 * R, 0, 0), R, 0.01, Vec3(0, 0.1, 0));
  sim.step();
  const auto& c = sim.pair_contacts().at(0);
  // -v_c,t dt, v_c,t = 0.1 m/s along y at mid-step (the force of the first step changes it by
  // a relative 1e-6 or so).
  BOOST_CHECK_CLOSE_FRACTION(c.tangential.overlap.y(), -0.1 * 1e-7, 1e-4);
}

// Eq. (1) for every pair: the contacts the engine holds are exactly the pairs that overlap,
// xi_n = R_i + R_j - |x_j - x_i| > 0, with the overlap it reports, at every step, found here by
// brute force over all pairs (nearest periodic image). Grains fly at 10 m/s (closing at up to
// 20 m/s: overlaps up to v/omega_1 = 0.13 R, below the 20 % stop), half a skin every 30 steps,
// so the neighbour lists are rebuilt often; the cell-grid scene is periodic along x and y, holds
// a grain five times larger than the others, and re-sorts the grains in memory.
struct CloudGrid : SceneTraits {
  using Neighbours = CellGrid;
  static constexpr std::array<bool, 3> periodic{true, true, false};
};
struct CloudPairs : SceneTraits {
  using Neighbours = AllPairs;
};
template <class Scene>
void contacts_are_the_overlapping_pairs(int n, bool large) {
  ContactSpec spec;
  spec.t_c = 1e-5;
  spec.mu = 0.3;
  Simulator<Walton, Scene> sim(Walton::Params::calibrate(spec), spec.t_c / 30);
  const double R = 5e-4, L = 0.01;
  sim.box = Box{Vec3::Zero(), Vec3(L, L, L)};
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  auto& p = sim.particles;
  if (large) p.add(Vec3(0.5 * L, 0.5 * L, 0.5 * L), 5 * R, 1e-3, Vec3(3, -2, 1));
  while (static_cast<int>(p.size()) < n) {  // no overlap at the start
    const Vec3 x(L * u(rng), L * u(rng), L * u(rng));
    bool free = true;
    for (std::size_t k = 0; k < p.size(); ++k) {
      Vec3 d = x - p.x[k];
      for (int a = 0; a < 3; ++a)
        if (Scene::periodic[a]) d[a] -= L * std::round(d[a] / L);
      free = free && d.norm() > R + p.R[k];
    }
    if (free) p.add(x, R, 1e-6, 10.0 * Vec3(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5).normalized());
  }
  if constexpr (Scene::periodic[0]) sim.resort_every = 3;
  long seen = 0;
  for (int step = 0; step < 600; ++step) {
    sim.step();
    std::map<std::pair<std::uint32_t, std::uint32_t>, double> want, got;
    for (std::size_t i = 0; i < p.size(); ++i)
      for (std::size_t j = 0; j < p.size(); ++j) {
        if (p.id[j] <= p.id[i]) continue;
        Vec3 d = p.x[j] - p.x[i];
        for (int a = 0; a < 3; ++a)
          if (Scene::periodic[a]) d[a] -= L * std::round(d[a] / L);
        const double xi = p.R[i] + p.R[j] - d.norm();
        if (xi > 0) want[{p.id[i], p.id[j]}] = xi;
      }
    for (const auto& c : sim.pair_contacts()) got[{p.id[c.i], p.id[c.j]}] = c.overlap;
    BOOST_TEST_INFO("step " << step);
    BOOST_REQUIRE_EQUAL(got.size(), want.size());
    for (const auto& [pair, xi] : want) {
      BOOST_REQUIRE(got.count(pair));
      BOOST_REQUIRE_SMALL(got[pair] - xi, 1e-12 * R);
    }
    seen += static_cast<long>(want.size());
  }
  BOOST_TEST_MESSAGE(seen << " contacts over 600 steps, " << sim.neighbour_builds() << " neighbour builds");
  BOOST_CHECK_GT(seen, 300);
  BOOST_CHECK_GT(sim.neighbour_builds(), 10);
}

BOOST_AUTO_TEST_CASE(contacts_are_the_overlapping_pairs_cell_grid) {
  contacts_are_the_overlapping_pairs<CloudGrid>(300, true);
}
BOOST_AUTO_TEST_CASE(contacts_are_the_overlapping_pairs_all_pairs) {
  contacts_are_the_overlapping_pairs<CloudPairs>(80, false);
}

// The spring through the engine's contact loop (Eqs. 2, 3, 6 as Simulator::evaluate applies
// them) against the exact solution, on a prescribed motion: contacts so soft (t_c = 1e4 s, no
// damping) that the grains keep their velocities and spins, so grain 2 passes grain 1 on a straight line
// (impact parameter 0.93 (R1 + R2): the normal turns by 43 degrees, the overlap reaches 0.7 mm,
// 18 % of R1, below the 20 % stop) while both spin in 3D. Then
//   xi_t' = -(v_c - (v_c.u) u) + (u x u') x xi_t,  v_c = v + u x (R1 w1 + R2 w2),
// integrated here with RK4 (1000 sub-steps per step) from the spring the engine holds at its
// first step in contact (the contact opens between samples: that first increment is another
// matter). The largest difference over the passage, relative to the largest spring, must fall
// at second order in dt (the symmetric split: mid-step plane, mid-step velocities).
BOOST_AUTO_TEST_CASE(spring_transport_is_second_order_along_a_passage) {
  struct Loose : SceneTraits {};
  ContactSpec spec;
  spec.e_n = 1.0; spec.e_t = 1.0; spec.t_c = 1e4;  // no dashpot: forces of order 1e-7 m/s^2
  spec.mu = std::numeric_limits<double>::infinity();
  const double R1 = 4e-3, R2 = 6e-3, D = R1 + R2, b = 0.93 * D, v = 1.0;
  const Vec3 vhat = Vec3(0.3, 1, -0.4).normalized(), nhat = vhat.cross(Vec3(1, 0, 0.2)).normalized();
  const Vec3 w1(30, -10, 20), w2(-5, 25, 15), arm = R1 * w1 + R2 * w2;
  const double T = 2 * std::sqrt(D * D - b * b) / v;  // time in contact
  auto rhs = [&](double t, const Vec3& xi, const Vec3& d0) {
    const Vec3 d = d0 + v * t * vhat, u = d.normalized();
    const Vec3 du = (v * vhat - (v * vhat).dot(u) * u) / d.norm();
    const Vec3 vc = v * vhat + u.cross(arm);
    return Vec3(-(vc - vc.dot(u) * u) + u.cross(du).cross(xi));
  };
  std::vector<double> lh, le;
  for (double n : {25.0, 50.0, 100.0, 200.0}) {
    double worst = 0;
    for (double phase : {0.13, 0.52, 0.81}) {
      const double dt = T / n;
      Simulator<Viscoelastic, Loose> sim(Viscoelastic::Params::calibrate(spec), dt);
      const Vec3 d0 = b * nhat - (0.5 * T + (2 + phase) * dt) * v * vhat;  // touches 2 + phase steps in
      sim.particles.add(Vec3::Zero(), R1, 1e-3, Vec3::Zero(), w1);
      sim.particles.add(d0, R2, 3e-3, v * vhat, w2);
      Vec3 xi = Vec3::Zero();
      double t = -1, scale = 0, err = 0;
      for (int k = 0; k < n + 10; ++k) {
        sim.step();
        if (sim.pair_contacts().empty()) { if (t >= 0) break; continue; }
        const Vec3 engine = sim.pair_contacts()[0].tangential.overlap;
        if (t < 0) {
          xi = engine;
        } else {
          const int sub = 1000;
          const double h = (sim.time - t) / sub;
          for (int s = 0; s < sub; ++s) {  // RK4
            const double ts = t + s * h;
            const Vec3 k1 = rhs(ts, xi, d0), k2 = rhs(ts + h / 2, xi + h / 2 * k1, d0),
                       k3 = rhs(ts + h / 2, xi + h / 2 * k2, d0), k4 = rhs(ts + h, xi + h * k3, d0);
            xi += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
          }
        }
        t = sim.time;
        scale = std::max(scale, xi.norm());
        err = std::max(err, (engine - xi).norm());
      }
      BOOST_REQUIRE_GT(scale, 0.5 * v * T);
      worst = std::max(worst, err / scale);
    }
    lh.push_back(std::log(1 / n));
    le.push_back(std::log(worst));
    BOOST_TEST_MESSAGE("dt = T/" << n << ": largest relative spring error " << worst);
  }
  const double order = (le.front() - le.back()) / (lh.front() - lh.back());
  BOOST_TEST_INFO("observed order " << order);
  BOOST_CHECK(order > 1.7 && order < 2.3);
}
