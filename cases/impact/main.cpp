// impact-<model>: a heavy sphere dropped on a settled bed (see impact.hpp). Example:
//   build/bin/impact-pournin_gross --bed ../shared/bench/bed_settled_20000.data --drop-height 0.05 --out out/impact
#include <iostream>
#include <sstream>

#include "../../src/run_control.hpp"
#include "impact.hpp"
#include "selected_model.hpp"

#include <omp.h>

int main(int argc, char** argv) {
  using namespace dem;
  return cli::run([&] {
    impact::Config cfg;
    std::string out = "out/impact";
    bool quiet = false;
    int threads = 0;
    cli::po::options_description d("impact-" + std::string(SelectedModel::name) + " options");
    d.add_options()("help,h", "this help")
        ("bed", cli::po::value(&cfg.bed)->default_value(cfg.bed), "settled bed (LAMMPS data, atom_style sphere)")
        ("replicate", cli::po::value(&cfg.replicate)->default_value(cfg.replicate), "n x n copies of the bed")
        ("diameter", cli::po::value(&cfg.diameter)->default_value(cfg.diameter), "projectile diameter (m)")
        ("projectile-density", cli::po::value(&cfg.projectile_density)->default_value(cfg.projectile_density),
         "projectile density (kg/m^3)")
        ("drop-height", cli::po::value(&cfg.drop_height)->default_value(cfg.drop_height),
         "free-fall height before the impact (m); impact speed sqrt(2 g h)")
        ("aim-x", cli::po::value(&cfg.aim_x)->default_value(cfg.aim_x), "impact point: x from the middle of the box (m)")
        ("aim-y", cli::po::value(&cfg.aim_y)->default_value(cfg.aim_y), "impact point: y from the middle of the box (m)")
        ("relax", cli::po::value(&cfg.relax)->default_value(cfg.relax), "the bed alone first (s)")
        ("settle", cli::po::value(&cfg.settle)->default_value(cfg.settle),
         "stop once the projectile has been slower than 1% of the impact speed this long (s)")
        ("max-time", cli::po::value(&cfg.max_time)->default_value(cfg.max_time), "longest run after the impact (s)")
        ("gravity", cli::po::value(&cfg.g)->default_value(cfg.g), "gravity (m/s^2)")
        ("dt", cli::po::value(&cfg.dt), "time step (s); default t_c/50")
        ("threads", cli::po::value(&threads)->default_value(0), "OpenMP threads (0: OMP_NUM_THREADS or all cores)")
        ("out", cli::po::value(&out)->default_value(out), "output folder");
    cli::VtkConfig vtk_cfg;
    cli::add_vtk_options(d, vtk_cfg);
    cli::add_contact_options(d, cfg.spec, true);
    cli::add_quiet_option(d, quiet);
    cli::Control control("impact", SelectedModel::name, {10000000000, 7 * 86400.0});
    control.add_options(d);
    if (!control.parse(argc, argv, d)) return 0;
    require(threads >= 0 && threads <= 1024, "--threads", threads, "0 <= threads <= 1024");
    if (threads > 0) omp_set_num_threads(threads);

    VtkOutput vtk = cli::vtk_output(vtk_cfg, out);
    control.attach(vtk);
    cli::Progress progress(quiet);
    cli::Stopwatch clock;
    const impact::Result r = impact::run<SelectedModel>(cfg, control, progress);
    const double seconds = clock.seconds();
    nlohmann::json j{{"model", SelectedModel::name},
                     {"case", "impact"},
                     {"parameters", cli::spec_json(cfg.spec, true)},
                     {"grains", r.grains},
                     {"diameter", cfg.diameter},
                     {"projectile_density", cfg.projectile_density},
                     {"drop_height", cfg.drop_height},
                     {"aim", {cfg.aim_x, cfg.aim_y}},
                     {"impact_speed", r.v0},
                     {"impact_energy", r.impact_energy},
                     {"final_depth", r.final_depth},
                     {"max_depth", r.max_depth},
                     {"total_drop", r.total_drop},
                     {"stopping_time", r.stopping_time >= 0 ? nlohmann::json(r.stopping_time) : nlohmann::json(nullptr)},
                     {"end_time", r.end_time},
                     {"dissipated", r.dissipated},
                     {"path_dissipated", r.path_dissipated},
                     {"stored", r.stored},
                     {"kinetic_left", r.kinetic_left},
                     {"potential_lost", r.potential_lost},
                     {"energy_balance_error", r.energy_balance_error},
                     {"max_projectile_contacts", r.max_projectile_contacts},
                     {"max_overlap_over_radius", r.max_overlap_ratio},
                     {"largest_contact_load", r.stability.largest_load},
                     {"smallest_scene_margin", r.stability.smallest_margin},
                     {"largest_stiffness_excess", r.stability.largest_stiffness_excess}};
    cli::add_run_cost(j, r.steps, seconds, vtk);
    const auto dir = cli::output_dir(out);
    std::ostringstream csv;
    csv << "time,depth,speed\n";
    csv.precision(10);
    for (const auto& s : r.samples) csv << s.time << "," << s.depth << "," << s.speed << "\n";
    cli::write_file_atomic(dir / "penetration.csv", csv.str());
    cli::write_json(dir / "summary.json", j);
    std::cout << SelectedModel::name << ": impact at " << r.v0 << " m/s, final depth " << r.final_depth << " m, "
              << (r.stopping_time >= 0 ? "stopped after " + fmt(r.stopping_time) + " s" : std::string("not stopped"))
              << ", dissipated " << r.dissipated / (r.impact_energy + r.potential_lost) * 100 << " % of the energy, "
              << r.steps << " steps, " << seconds << " s\n";
    control.finish();
    return 0;
  });
}
