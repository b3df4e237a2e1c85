// Probe (24 December, not built by CMake): the lean viscoelastic contact kernel (overlap, normal
// law, mid-step contact velocity, spring transport, predicted tangential velocity, tangential law
// with the Coulomb cut, force) over synthetic slot lists on a cubic lattice, structure of arrays.
// 'flat': one loop over all slots, which GCC 12 vectorises with AVX-512 gathers (GCC 12 ignores
// '#pragma GCC novector'); 'rows': the same body in a loop over rows of slots, which it leaves
// scalar. README, Performance, 'Tried and not adopted'; the performance log has the figures.
//   g++ -std=c++20 -O3 -march=native -fno-math-errno -ffp-contract=off vector-slots-probe.cpp -o probe
//   ./probe N reps p_far p_slide random_rows first_mode slots_per_row   (e.g. ./probe 20000 200 0 0 0 0 2.2)
// Probe: the viscoelastic contact kernel (overlap, normal law, mid-step velocity, spring
// transport, tangential law with Coulomb cut, torque arm) over slot lists, scalar vs omp simd.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdint>
#include <random>
#include <vector>
/*FN*/
struct Soa { std::vector<double> x, y, z; void resize(size_t n) { x.resize(n); y.resize(n); z.resize(n); } };


#include <cstdlib>
#define KPARAMS const double* __restrict Xx, const double* __restrict Xy, const double* __restrict Xz, const double* __restrict Vx, const double* __restrict Vy, const double* __restrict Vz, const double* __restrict Wx, const double* __restrict Wy, const double* __restrict Wz, const double* __restrict VRx, const double* __restrict VRy, const double* __restrict VRz, const double* __restrict WRx, const double* __restrict WRy, const double* __restrict WRz, const double* __restrict Rr, const double* __restrict me, const double* __restrict mtp, double* __restrict SUx, double* __restrict SUy, double* __restrict SUz, double* __restrict SPx, double* __restrict SPy, double* __restrict SPz, double* __restrict Fx_, double* __restrict Fy_, double* __restrict Fz_, double* __restrict Ax_, double* __restrict Ay_, double* __restrict Az_, const int* __restrict Ip, const int* __restrict Jp, const double kn, const double cn, const double kt, const double ct, const double mu, const double sdt
#define BODY  \
    const int i = Ip[s], j = Jp[s]; \
    double dx = Xx[j] - Xx[i], dy = Xy[j] - Xy[i], dz = Xz[j] - Xz[i]; \
    const double reach = Rr[i] + Rr[j], r2 = dx * dx + dy * dy + dz * dz; \
    const double dist = std::sqrt(r2), xi = reach - dist, inv = 1.0 / dist; \
    const bool touch = r2 < reach * reach; \
    const double ux = dx * inv, uy = dy * inv, uz = dz * inv; \
    const double dvx = VRx[j] - VRx[i], dvy = VRy[j] - VRy[i], dvz = VRz[j] - VRz[i]; \
    const double rate = -(dvx * ux + dvy * uy + dvz * uz); \
    const double m = me[s]; \
    const double phi0 = m * (kn * xi + cn * rate); const double phi = phi0 > 0.0 ? phi0 : 0.0; \
    \
    const double mx = 0.5 * (SUx[s] + ux), my = 0.5 * (SUy[s] + uy), mz = 0.5 * (SUz[s] + uz); \
    const double ax = Rr[i] * Wx[i] + Rr[j] * Wx[j], ay = Rr[i] * Wy[i] + Rr[j] * Wy[j], az = Rr[i] * Wz[i] + Rr[j] * Wz[j]; \
    const double vcx = Vx[j] - Vx[i] + (my * az - mz * ay), vcy = Vy[j] - Vy[i] + (mz * ax - mx * az), \
                 vcz = Vz[j] - Vz[i] + (mx * ay - my * ax); \
    \
    const double Mx = SUx[s] + ux, My = SUy[s] + uy, Mz = SUz[s] + uz; \
    const double t2 = 2.0 / (Mx * Mx + My * My + Mz * Mz); \
    const double su = SPx[s] * ux + SPy[s] * uy + SPz[s] * uz; \
    double rx = SPx[s] - t2 * su * Mx, ry = SPy[s] - t2 * su * My, rz = SPz[s] - t2 * su * Mz; \
    const double vm = 0.5 * t2 * (vcx * Mx + vcy * My + vcz * Mz); \
    double ix = -sdt * (vcx - vm * Mx), iy = -sdt * (vcy - vm * My), iz = -sdt * (vcz - vm * Mz); \
    double iu = ix * ux + iy * uy + iz * uz; ix -= iu * ux; iy -= iu * uy; iz -= iu * uz; \
    rx += ix; ry += iy; rz += iz; \
    double ru = rx * ux + ry * uy + rz * uz; rx -= ru * ux; ry -= ru * uy; rz -= ru * uz; \
    \
    const double bx = Rr[i] * WRx[i] + Rr[j] * WRx[j], by = Rr[i] * WRy[i] + Rr[j] * WRy[j], bz = Rr[i] * WRz[i] + Rr[j] * WRz[j]; \
    double px = dvx + (uy * bz - uz * by), py = dvy + (uz * bx - ux * bz), pz = dvz + (ux * by - uy * bx); \
    const double pu = px * ux + py * uy + pz * uz; px -= pu * ux; py -= pu * uy; pz -= pu * uz; \
    const double mtt = mtp[s]; \
    double fx = -mtt * (kt * rx + ct * -px), fy = -mtt * (kt * ry + ct * -py), fz = -mtt * (kt * rz + ct * -pz); \
    const double f2 = fx * fx + fy * fy + fz * fz, lim = mu_s * phi; \
    if (f2 > lim * lim) {  \
      const double sc = lim / std::sqrt(f2); \
      fx *= sc; fy *= sc; fz *= sc; \
      rx = -fx / (mtt * kt); ry = -fy / (mtt * kt); rz = -fz / (mtt * kt); \
    } \
    const double Fx = phi * ux + fx, Fy = phi * uy + fy, Fz = phi * uz + fz; \
    if (touch) { \
      SPx[s] = rx; SPy[s] = ry; SPz[s] = rz; SUx[s] = ux; SUy[s] = uy; SUz[s] = uz; \
      Fx_[s] = Fx; Fy_[s] = Fy; Fz_[s] = Fz; \
      Ax_[s] = Fy * uz - Fz * uy; Ay_[s] = Fz * ux - Fx * uz; Az_[s] = Fx * uy - Fy * ux; \
    } \
 
template <int Mode>
__attribute__((noinline)) void run(int S, const int* __restrict row, int n, double* __restrict own, const double* __restrict mus, KPARAMS) {
  if constexpr (Mode == 0) {
#pragma GCC novector
    for (int s = 0; s < S; ++s) { const double mu_s = mus[s]; BODY }
  } else {
    for (int i = 0; i < n; ++i) {
      double ox = 0;
#pragma GCC novector
      for (int s = row[i]; s < row[i + 1]; ++s) { const double mu_s = mus[s]; BODY ox -= Fx_[s]; }
      own[i] = ox;
    }
  }
}
int main(int argc, char** argv) {
  const int N = argc > 1 ? atoi(argv[1]) : 20000;
  const double spg = argc > 7 ? atof(argv[7]) : 2.2; const int S = int(spg * N);
  std::mt19937 g(1);
  std::uniform_real_distribution<double> U(-1, 1);
  // grains on a jittered cubic lattice of spacing 0.99 d so neighbours touch
  const int side = int(std::cbrt(N)) + 1;
  Soa X, V, W, VR, WR; std::vector<double> R(N, 0.5e-3);
  X.resize(N); V.resize(N); W.resize(N); VR.resize(N); WR.resize(N);
  for (int i = 0; i < N; ++i) {
    X.x[i] = (i % side) * 0.999e-3; X.y[i] = (i / side % side) * 0.999e-3; X.z[i] = (i / side / side) * 0.999e-3;
    V.x[i] = U(g) * 1e-3; V.y[i] = U(g) * 1e-3; V.z[i] = U(g) * 1e-3;
    W.x[i] = U(g); W.y[i] = U(g); W.z[i] = U(g);
    VR.x[i] = V.x[i]; VR.y[i] = V.y[i]; VR.z[i] = V.z[i]; WR.x[i] = W.x[i]; WR.y[i] = W.y[i]; WR.z[i] = W.z[i];
  }
  const int off[3] = {1, side, side * side};
  const double p_far = argc > 3 ? atof(argv[3]) : 0.0, p_slide = argc > 4 ? atof(argv[4]) : 0.0;
  const int random_rows = argc > 5 ? atoi(argv[5]) : 0;
  std::vector<int> rowv(N + 1, 0), I(S), J(S);
  std::vector<double> mus(S, 0.5), own(N);
  std::uniform_real_distribution<double> U01(0, 1);
  {
    // rows: lengths 0..5 with mean S/N (random), or the even split
    std::vector<int> len(N, 0);
    if (random_rows) { for (int s = 0; s < S; ++s) len[std::uniform_int_distribution<int>(0, N - 1)(g)]++; }
    else for (int s = 0; s < S; ++s) len[s * (long)N / S]++;
    for (int i = 0; i < N; ++i) rowv[i + 1] = rowv[i] + len[i];
    for (int i = 0; i < N; ++i) for (int s = rowv[i], k = 0; s < rowv[i + 1]; ++s, ++k) {
      I[s] = i;
      J[s] = (i + (U01(g) < p_far ? 2 * side : off[k % 3])) % N;
      if (U01(g) < p_slide) mus[s] = 1e-4;
    }
  }
  Soa SU, SP, F, A;  // slot: last normal, spring; out: force, arm
  SU.resize(S); SP.resize(S); F.resize(S); A.resize(S);
  for (int s = 0; s < S; ++s) { SU.x[s] = 1; SU.y[s] = 0; SU.z[s] = 0; SP.x[s] = 0; SP.y[s] = 1e-7; SP.z[s] = 0; }
  std::vector<double> meff(S, 1e-6), mt(S, 0.7e-6);
  const double kn = 1e7, cn = 10, kt = 2.0 / 7 * kn, ct = 5, mu = 0.5, dt = 2e-6, sdt = dt; (void)dt;
    const int reps = argc > 2 ? atoi(argv[2]) : 200;
  const int first = argc > 6 ? atoi(argv[6]) : 0;
  for (int mm = 0; mm < 2; ++mm) {
    const int mode = mm ^ first;
    for (int s = 0; s < S; ++s) { SU.x[s] = 1; SU.y[s] = 0; SU.z[s] = 0; SP.x[s] = 0; SP.y[s] = 1e-7; SP.z[s] = 0; }
    double best = 1e9;
    for (int r = 0; r < 5; ++r) {
      auto t0 = std::chrono::steady_clock::now();
      for (int k = 0; k < reps; ++k) {
        if (mode == 0) run<0>(S, rowv.data(), N, own.data(), mus.data(), X.x.data(), X.y.data(), X.z.data(), V.x.data(), V.y.data(), V.z.data(), W.x.data(), W.y.data(), W.z.data(), VR.x.data(), VR.y.data(), VR.z.data(), WR.x.data(), WR.y.data(), WR.z.data(), R.data(), meff.data(), mt.data(), SU.x.data(), SU.y.data(), SU.z.data(), SP.x.data(), SP.y.data(), SP.z.data(), F.x.data(), F.y.data(), F.z.data(), A.x.data(), A.y.data(), A.z.data(), I.data(), J.data(), kn, cn, kt, ct, mu, sdt);
        else run<1>(S, rowv.data(), N, own.data(), mus.data(), X.x.data(), X.y.data(), X.z.data(), V.x.data(), V.y.data(), V.z.data(), W.x.data(), W.y.data(), W.z.data(), VR.x.data(), VR.y.data(), VR.z.data(), WR.x.data(), WR.y.data(), WR.z.data(), R.data(), meff.data(), mt.data(), SU.x.data(), SU.y.data(), SU.z.data(), SP.x.data(), SP.y.data(), SP.z.data(), F.x.data(), F.y.data(), F.z.data(), A.x.data(), A.y.data(), A.z.data(), I.data(), J.data(), kn, cn, kt, ct, mu, sdt);
      }
      best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
    double cs = 0; for (int s = 0; s < S; ++s) cs += F.x[s] + SP.y[s];
    long slid = 0; for (int s = 0; s < S; ++s) { double f2 = F.x[s]*F.x[s]; (void)f2; }
    std::printf("%s: %.2f ns per slot  (%g)\n", mode ? "rows" : "flat", 1e9 * best / reps / S, cs); (void)slid;
  }
}
