// accuracy-cost: what the event-aware integrator costs per step against plain velocity Verlet,
// measured in one process, the two interleaved, best of --repeats (runs on this shared machine
// vary by up to 25 %):
//   column  the bead column at l_i = 0 (10 beads, the paper's; longer chains take far longer to come apart), the
//           viscoelastic model with its ledgers (the case as it runs)
//   dense   the benchmark bed (cases/benchmark: 20,000 grains, about 3 contacts per grain,
//           neighbour lists, walls, rotation), the lean viscoelastic model, one thread
// Example: build/bin/accuracy-cost --bed ../shared/bench/bed_settled_20000.data --out out/cost
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <iostream>

#include "../../models/viscoelastic.hpp"
#include "../../src/cli.hpp"
#include "../benchmark/benchmark.hpp"
#include "../column/column.hpp"

namespace {
struct Quiet {
  void operator()(long, double) const {}
};
}  // namespace

int main(int argc, char** argv) {
  using namespace dem;
  return cli::run([&] {
    benchmark::Config bench;
    bench.steps = 1000;
    bench.warmup = 200;
    int repeats = 3;
    std::string out = "out/cost";
    bool no_dense = false;
    cli::po::options_description d("accuracy-cost options");
    d.add_options()("help,h", "this help")
        ("bed", cli::po::value(&bench.bed)->default_value(bench.bed), "benchmark bed (LAMMPS data)")
        ("steps", cli::po::value(&bench.steps)->default_value(bench.steps), "timed steps on the bed")
        ("repeats", cli::po::value(&repeats)->default_value(repeats), "best of this many, each policy in turn")
        ("no-dense", cli::po::bool_switch(&no_dense), "the column only")
        ("out", cli::po::value(&out)->default_value(out), "output folder");
    if (!cli::parse(argc, argv, d)) return 0;
    require(repeats >= 1 && repeats <= 100, "--repeats", repeats, "1 <= repeats <= 100");
    require(bench.steps >= 1, "--steps", double(bench.steps), "steps >= 1");
    omp_set_num_threads(1);

    nlohmann::json j{{"repeats", repeats}};
    for (int beads : {10}) {
      column::Config c;
      c.beads = beads;
      c.gap = 0.0;
      double best[2] = {1e300, 1e300};
      long steps[2] = {0, 0};
      // Enough repeats of the short runs to time microseconds: about 0.2 s per measurement.
      const int inner = 30;
      for (int r = 0; r < repeats; ++r)
        for (int k = 0; k < 2; ++k) {
          const auto t0 = std::chrono::steady_clock::now();
          long n = 0;
          for (int i = 0; i < inner; ++i)
            n += k == 0 ? column::run<Viscoelastic, VelocityVerlet>(c).steps : column::run<Viscoelastic, EventVerlet>(c).steps;
          const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          best[k] = std::min(best[k], s / n);
          steps[k] = n / inner;
        }
      j["column_" + std::to_string(beads)] = {{"verlet_seconds_per_step", best[0]}, {"event_seconds_per_step", best[1]},
                                              {"verlet_steps", steps[0]}, {"event_steps", steps[1]},
                                              {"ratio", best[1] / best[0]}};
      std::cout << "column, " << beads << " beads, l_i = 0: " << best[0] * 1e6 << " us/step (verlet), " << best[1] * 1e6
                << " us/step (event): ratio " << best[1] / best[0] << std::endl;
    }
    if (!no_dense) {
      double best[2] = {1e300, 1e300};
      std::size_t grains = 0;
      for (int r = 0; r < repeats; ++r)
        for (int k = 0; k < 2; ++k) {
          const benchmark::Result res = k == 0 ? benchmark::run<Viscoelastic, VelocityVerlet>(bench, Quiet{})
                                               : benchmark::run<Viscoelastic, EventVerlet>(bench, Quiet{});
          best[k] = std::min(best[k], res.seconds / res.steps);
          grains = res.grains;
        }
      j["dense"] = {{"grains", grains}, {"steps", bench.steps}, {"verlet_seconds_per_step", best[0]},
                    {"event_seconds_per_step", best[1]}, {"ratio", best[1] / best[0]}};
      std::cout << "dense bed, " << grains << " grains: " << best[0] * 1e3 << " ms/step (verlet), " << best[1] * 1e3
                << " ms/step (event): ratio " << best[1] / best[0] << std::endl;
    }
    const auto dir = cli::output_dir(out);
    cli::write_json(dir / "cost.json", j);
    return 0;
  });
}
