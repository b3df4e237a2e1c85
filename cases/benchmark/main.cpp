// benchmark-<model>: the cost of a step on the benchmark bed (see benchmark.hpp). Example:
//   build/bin/benchmark-viscoelastic --bed ../shared/bench/bed_settled_20000.data --threads 1
// cases/benchmark/run runs it side by side with LAMMPS and LIGGGHTS.
#include <omp.h>

#include <iostream>

#include "../../src/run_control.hpp"
#include "benchmark.hpp"
#include "selected_model.hpp"

int main(int argc, char** argv) {
  using namespace dem;
  return cli::run([&] {
    benchmark::Config cfg;
    std::string out = "out/benchmark";
    int threads = 0;
    bool quiet = false;
    cli::po::options_description d("benchmark-" + std::string(SelectedModel::name) + " options");
    d.add_options()("help,h", "this help")
        ("bed", cli::po::value(&cfg.bed)->default_value(cfg.bed), "bed file (LAMMPS data, atom_style sphere)")
        ("replicate", cli::po::value(&cfg.replicate)->default_value(cfg.replicate), "n x n copies in x and y")
        ("steps", cli::po::value(&cfg.steps)->default_value(cfg.steps), "timed steps")
        ("warmup", cli::po::value(&cfg.warmup)->default_value(cfg.warmup), "untimed steps first")
        ("threads", cli::po::value(&threads)->default_value(0), "OpenMP threads (0: OMP_NUM_THREADS or all cores)")
        ("resort-every", cli::po::value(&cfg.resort_every)->default_value(cfg.resort_every),
         "re-sort the grains along a space-filling curve every N neighbour builds (0: never)")
        ("skin", cli::po::value(&cfg.skin)->default_value(cfg.skin), "neighbour skin (m)")
        ("out", cli::po::value(&out)->default_value(out), "output folder");
    cli::add_quiet_option(d, quiet);
    // Provenance (OUT/config.ini, OUT/provenance.json), --max-steps (warm-up and timed steps
    // together) and --max-wall-seconds; no checkpoints (a measurement is not resumed), and the
    // folder's files are replaced (cases/benchmark/run repeats into one folder).
    cli::Control control("benchmark", SelectedModel::name, {1000000000, 86400.0, false, false});
    control.add_options(d);
    if (!control.parse(argc, argv, d)) return 0;
    require(threads >= 0 && threads <= 1024, "--threads", threads, "0 <= threads <= 1024");
    if (threads > 0) omp_set_num_threads(threads);
    cli::Progress progress(quiet);
    const benchmark::Result r = benchmark::run<SelectedModel>(cfg, progress, control);
    nlohmann::json j{{"code", "ours"},
                     {"model", SelectedModel::name},
                     {"case", "benchmark"},
                     {"N", r.grains},
                     {"threads", omp_get_max_threads()},
                     {"steps", r.steps},
                     {"seconds", r.seconds},
                     {"cpu_seconds", r.cpu_seconds},
                     {"particle_steps_per_second", r.particle_steps_per_second},
                     {"contacts_per_grain", r.contacts_per_grain},
                     {"slots_per_grain", r.slots_per_grain},
                     {"near_slots_per_grain", r.near_slots_per_grain},
                     {"neighbour_builds", r.builds},
                     {"near_builds", r.near_builds},
                     {"bytes_per_grain", r.bytes_per_grain},
                     {"bytes_per_contact_slot", r.bytes_per_slot},
                     {"kinetic_energy_start", r.kinetic_energy_start},
                     {"kinetic_energy_end", r.kinetic_energy_end},
                     {"max_overlap", r.max_overlap},
                     {"largest_contact_load", r.stability.largest_load},
                     {"smallest_scene_margin", r.stability.smallest_margin},
                     {"largest_stiffness_excess", r.stability.largest_stiffness_excess}};
    const auto dir = cli::output_dir(out);
    cli::write_json(dir / "summary.json", j);
    std::cout << j.dump() << "\n";
    control.finish();
    return 0;
  });
}
