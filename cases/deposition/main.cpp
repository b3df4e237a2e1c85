// deposition-<model>: rain grains into a box and let them settle (see deposition.hpp). Example:
//   build/bin/deposition-viscoelastic --grains 10000 --out out/deposition
#include <fstream>
#include <iostream>

#include "../../src/run_control.hpp"
#include "deposition.hpp"
#include "selected_model.hpp"

int main(int argc, char** argv) {
  using namespace dem;
  return cli::run([&] {
    deposition::Config cfg;
    std::string out = "out/deposition";
    bool quiet = false;
    cli::po::options_description d("deposition-" + std::string(SelectedModel::name) + " options");
    d.add_options()("help,h", "this help")
        ("grains", cli::po::value(&cfg.grains)->default_value(cfg.grains), "number of grains N")
        ("radius", cli::po::value(&cfg.radius)->default_value(cfg.radius), "mean grain radius (m)")
        ("spread", cli::po::value(&cfg.spread)->default_value(cfg.spread),
         "radii uniform in radius * [1 - spread, 1 + spread], 0 <= spread < 1")
        ("density", cli::po::value(&cfg.density)->default_value(cfg.density), "grain density (kg/m^3)")
        ("width", cli::po::value(&cfg.width)->default_value(cfg.width), "box side (m); 0: 25 mean diameters")
        ("side-walls", cli::po::bool_switch(&cfg.side_walls), "four side walls instead of periodic sides")
        ("settle-ke", cli::po::value(&cfg.settle_ke)->default_value(cfg.settle_ke),
         "settled when the kinetic energy < settle_ke * N m g d")
        ("max-time", cli::po::value(&cfg.max_time)->default_value(cfg.max_time), "stop at this time if not settled (s)")
        ("gravity", cli::po::value(&cfg.g)->default_value(cfg.g), "gravity (m/s^2)")
        ("seed", cli::po::value(&cfg.seed)->default_value(cfg.seed), "random seed of radii and placement")
        ("dt", cli::po::value(&cfg.dt), "time step (s); default t_c/50")
        ("out", cli::po::value(&out)->default_value(out), "output folder");
    cli::VtkConfig vtk_cfg;
    cli::add_vtk_options(d, vtk_cfg);
    cli::add_contact_options(d, cfg.spec, true);
    cli::add_quiet_option(d, quiet);
    cli::Control control("deposition", SelectedModel::name, {10000000000, 7 * 86400.0});
    control.add_options(d);
    if (!control.parse(argc, argv, d)) return 0;

    VtkOutput vtk = cli::vtk_output(vtk_cfg, out);
    control.attach(vtk);
    cli::Progress progress(quiet);
    cli::Stopwatch clock;
    const deposition::Result r = cfg.side_walls
                                     ? deposition::run<SelectedModel, false>(cfg, control, progress)
                                     : deposition::run<SelectedModel, true>(cfg, control, progress);
    const double seconds = clock.seconds();
    nlohmann::json j{{"model", SelectedModel::name},
                     {"case", "deposition"},
                     {"parameters", cli::spec_json(cfg.spec, true)},
                     {"grains", r.grains_kept},
                     {"sides", cfg.side_walls ? "walls" : "periodic"},
                     {"settled", r.settled},
                     {"settling_time", r.settled ? nlohmann::json(r.settling_time) : nlohmann::json(nullptr)},
                     {"end_time", r.end_time},
                     {"kinetic_energy", r.kinetic_energy},
                     {"kinetic_energy_over_N_m_g_d", r.kinetic_energy / r.ke_scale},
                     {"packing_fraction", r.packing_fraction},
                     {"bulk_slab", {r.bulk_from, r.bulk_to}},
                     {"surface", r.surface},
                     {"coordination", r.coordination},
                     {"coordination_bulk", r.coordination_bulk},
                     {"no_contact_fraction", r.no_contact_fraction},
                     {"pair_contacts", r.pair_contacts},
                     {"wall_contacts", r.wall_contacts},
                     {"max_overlap_over_radius", r.max_overlap_ratio},
                     {"largest_contact_load", r.stability.largest_load},
                     {"smallest_scene_margin", r.stability.smallest_margin},
                     {"largest_stiffness_excess", r.stability.largest_stiffness_excess},
                     {"static_overlap_over_radius", r.static_overlap_ratio},
                     {"outside_box", r.outside_box},
                     {"neighbour_builds", r.builds}};
    cli::add_run_cost(j, r.steps, seconds, vtk);
    j["particle_steps_per_second"] = double(r.grains_kept) * r.steps / seconds;
    const auto dir = cli::output_dir(out);
    write_bed(dir / "bed.data", r.bed,
              std::string("deposition-") + SelectedModel::name + ": settled bed, t = " + fmt(r.end_time) + " s");
    std::ostringstream ke;
    ke << "time,kinetic_energy\n";
    for (const auto& [t, e] : r.ke_history) ke << t << "," << e << "\n";
    cli::write_file_atomic(dir / "kinetic_energy.csv", ke.str());
    cli::write_json(dir / "summary.json", j);
    std::cout << SelectedModel::name << ": " << r.grains_kept << " grains, "
              << (r.settled ? "settled at t = " + fmt(r.settling_time) + " s" : "not settled by t = " + fmt(r.end_time) + " s")
              << ", packing fraction " << r.packing_fraction << ", coordination " << r.coordination_bulk
              << " (bulk), " << r.steps << " steps, " << seconds << " s\n";
    control.finish();
    return 0;
  });
}
