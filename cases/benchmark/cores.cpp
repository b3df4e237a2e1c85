// benchmark-cores: do this machine's CPUs behave as separate cores? A speed-up from one to two
// threads below 2 means something: either the threads share a core (SMT siblings share its
// arithmetic units), or the program waits on memory, or its loop is unbalanced. This program
// tells the first two apart. Each thread runs the same fixed work, first alone, then two at
// once; the time per thread stays the same on separate cores.
//   fma    16 independent multiply-add chains: the floating-point pipes, no memory
//   sqrt   8 independent square-root chains: the divide / square-root unit (the contact loop
//          has a square root and two divisions per slot)
//   triad  z = x + a y + b z over 3 x 200 MB per thread: memory bandwidth
//   chase  dependent reads in a random cycle over 0.5 .. 256 MB per thread: the latency of a
//          read that misses (what a slot's partner data costs when the prefetch misses it)
// Example: build/bin/benchmark-cores (OMP_PROC_BIND=spread to pin the threads apart).
//
// --pingpong [A B]: only the round trip of one cache line between two threads pinned to CPUs A
// and B (default: the first two this process may use), in ns, median of 9 batches, on one line.
// On the hosts we run on it moves between about 100 and 300 - 480 ns for minutes at a time, and
// the two-thread rate of the 20k bed follows it (README, Performance, "Two threads"), so
// cases/benchmark/run records it beside each run.
#include <omp.h>
#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <thread>
#include <vector>

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// m and c come from a volatile: the compiler cannot fold the chains away.
double fma_chains(long n, double m, double c) {
  double a[16];
  for (int k = 0; k < 16; ++k) a[k] = 1.0 + k * 1e-9;
  for (long i = 0; i < n; ++i)
#pragma GCC unroll 16
    for (int k = 0; k < 16; ++k) a[k] = a[k] * m + c;
  double s = 0;
  for (double x : a) s += x;
  return s;
}

double sqrt_chains(long n) {
  double a[8];
  for (int k = 0; k < 8; ++k) a[k] = 2.0 + k;
  for (long i = 0; i < n; ++i)
#pragma GCC unroll 8
    for (int k = 0; k < 8; ++k) a[k] = __builtin_sqrt(a[k] + 1.0);
  double s = 0;
  for (double x : a) s += x;
  return s;
}

// Nanoseconds per read of a chase through one random cycle over `bytes` (64-byte records, one
// cache line each, so that every read is a new line).
double chase_ns(std::size_t bytes, std::uint32_t seed) {
  struct alignas(64) Line { std::uint32_t next; };
  const std::size_t n = std::max<std::size_t>(bytes / sizeof(Line), 2);
  std::vector<std::uint32_t> order(n);
  for (std::size_t k = 0; k < n; ++k) order[k] = static_cast<std::uint32_t>(k);
  std::mt19937 g(seed);
  std::shuffle(order.begin(), order.end(), g);
  std::vector<Line> line(n);
  for (std::size_t k = 0; k < n; ++k) line[order[k]].next = order[(k + 1) % n];
  const std::size_t reads = 20000000;
  std::uint32_t at = order[0];
  for (std::size_t k = 0; k < std::min(n, reads); ++k) at = line[at].next;  // warm: one lap at most
  const auto t0 = std::chrono::steady_clock::now();
  for (std::size_t k = 0; k < reads; ++k) at = line[at].next;
  const double t = seconds_since(t0);
  return at == 0xffffffffu ? -1.0 : 1e9 * t / reads;
}

bool pin_to(int cpu) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  return pthread_setaffinity_np(pthread_self(), sizeof(set), &set) == 0;
}

// One line, two threads: the first writes 2k + 1 when it reads 2k, the second 2k + 2 when it
// reads 2k + 1, so each round trip moves the line to the other core and back. Both threads
// are pinned before the first trip: two spinning threads on one CPU would take a time slice
// per trip.
int pingpong(int a, int b) {
  struct alignas(64) Line { std::atomic<std::uint64_t> v{0}; };
  Line line;
  const std::uint64_t trips = 20000;
  std::vector<double> ns;
  for (int batch = 0; batch < 9; ++batch) {
    line.v.store(0);
    std::atomic<int> ready{0}, go{0};  // 1: pinned / start, -1: not pinned / give up
    std::thread other([&] {
      ready.store(pin_to(b) ? 1 : -1);
      while (go.load() == 0) std::this_thread::yield();
      if (go.load() < 0) return;
      for (std::uint64_t k = 0; k < trips; ++k) {
        while (line.v.load(std::memory_order_acquire) != 2 * k + 1) {}
        line.v.store(2 * k + 2, std::memory_order_release);
      }
    });
    const bool ok = pin_to(a);
    while (ready.load() == 0) std::this_thread::yield();
    const bool both = ok && ready.load() > 0;
    go.store(both ? 1 : -1);
    if (!both) {
      other.join();
      std::fprintf(stderr, "error: --pingpong: cannot pin threads to CPUs %d and %d (allowed: CPUs this process may use)\n", a, b);
      return 2;
    }
    const auto t0 = std::chrono::steady_clock::now();
    for (std::uint64_t k = 0; k < trips; ++k) {
      line.v.store(2 * k + 1, std::memory_order_release);
      while (line.v.load(std::memory_order_acquire) != 2 * k + 2) {}
    }
    ns.push_back(1e9 * seconds_since(t0) / trips);
    other.join();
  }
  std::sort(ns.begin(), ns.end());
  std::printf("pingpong CPU %d <-> CPU %d: %.1f ns per round trip (median of 9 batches of %llu; %.1f - %.1f)\n", a, b,
              ns[4], static_cast<unsigned long long>(trips), ns.front(), ns.back());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc > 1) {
    if (std::string(argv[1]) != "--pingpong" || (argc != 2 && argc != 4)) {
      std::fprintf(stderr, "error: usage: benchmark-cores [--pingpong [CPU_A CPU_B]]\n");
      return 2;
    }
    std::vector<int> cpus;
    for (int k = 2; k < argc; ++k) {
      char* end = nullptr;
      const long c = std::strtol(argv[k], &end, 10);
      if (*end != '\0' || c < 0 || c >= CPU_SETSIZE) {
        std::fprintf(stderr, "error: --pingpong: CPU '%s' is out of range: allowed 0 .. %d\n", argv[k], CPU_SETSIZE - 1);
        return 2;
      }
      cpus.push_back(static_cast<int>(c));
    }
    if (cpus.empty()) {  // the first two this process may use
      cpu_set_t set;
      CPU_ZERO(&set);
      sched_getaffinity(0, sizeof(set), &set);
      for (int c = 0; c < CPU_SETSIZE && cpus.size() < 2; ++c)
        if (CPU_ISSET(c, &set)) cpus.push_back(c);
      if (cpus.size() < 2) {
        std::fprintf(stderr, "error: --pingpong needs two CPUs; this process may use %zu\n", cpus.size());
        return 2;
      }
    }
    return pingpong(cpus[0], cpus[1]);
  }
  volatile double mv = 0.999999999, cv = 1e-9;
  const long n = 400000000;
  const std::size_t m = 25000000;
  std::printf("seconds per thread, the same work on each thread (separate cores: the same time for 1 and 2)\n");
  for (int threads : {1, 2}) {
    double sink = 0, fma = 0, sq = 0, triad = 0;
    auto t0 = std::chrono::steady_clock::now();
#pragma omp parallel num_threads(threads) reduction(+ : sink)
    sink += fma_chains(n, mv, cv);
    fma = seconds_since(t0);
    t0 = std::chrono::steady_clock::now();
#pragma omp parallel num_threads(threads) reduction(+ : sink)
    sink += sqrt_chains(n / 8);
    sq = seconds_since(t0);
#pragma omp parallel num_threads(threads) reduction(+ : sink)
    {
      std::vector<double> x(m, 1.0), y(m, 2.0), z(m, 0.0);  // each thread its own, first touched by it
#pragma omp barrier
      const auto s0 = std::chrono::steady_clock::now();
      for (int r = 0; r < 5; ++r)
        for (std::size_t i = 0; i < m; ++i) z[i] = x[i] + 1.0001 * y[i] + 1e-9 * z[i];
      const double t = seconds_since(s0);
#pragma omp critical
      triad = std::max(triad, t);
      sink += z[m / 2];
    }
    std::printf("threads %d: fma %.3f s, sqrt %.3f s, triad %.3f s (%.1f GB/s per thread)   [%g]\n", threads, fma, sq,
                triad, 5.0 * 4 * 8 * m / triad / 1e9, sink);
  }
  std::printf("latency of dependent random reads, ns per read (per thread; 1 thread, then 2 at once)\n");
  for (double mb : {0.5, 4.0, 16.0, 64.0, 256.0}) {
    double ns[2] = {0, 0};
    for (int threads : {1, 2}) {
#pragma omp parallel num_threads(threads)
      {
        const double t = chase_ns(static_cast<std::size_t>(mb * 1e6), 7u + omp_get_thread_num());
#pragma omp critical
        ns[threads - 1] = std::max(ns[threads - 1], t);
      }
    }
    std::printf("  %6.1f MB: %6.1f ns alone, %6.1f ns side by side\n", mb, ns[0], ns[1]);
  }
  return 0;
}
