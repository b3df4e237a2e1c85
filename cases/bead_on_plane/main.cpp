// bead_on_plane-<model>: Fig. 6 (see bead_on_plane.hpp). Example:
//   build/bin/bead_on_plane-pournin --e-n 0.95 --alpha 0.9 --out out/bead
#include <iostream>
#include <sstream>

#include "../../models/pournin.hpp"
#include "../../models/viscoelastic.hpp"
#include "../../models/walton.hpp"
#include "../../src/run_control.hpp"
#include "bead_on_plane.hpp"
#include "selected_model.hpp"

int main(int argc, char** argv) {
  using namespace dem;
  return cli::run([&] {
    bead_on_plane::Config cfg;
    std::string out = "out/bead_on_plane";
    cli::po::options_description d("bead_on_plane-" + std::string(SelectedModel::name) + " options");
    d.add_options()("help,h", "this help")
        ("mass", cli::po::value(&cfg.mass)->default_value(cfg.mass), "bead mass (kg)")
        ("radius", cli::po::value(&cfg.radius)->default_value(cfg.radius), "bead radius (m)")
        ("gravity", cli::po::value(&cfg.g)->default_value(cfg.g), "gravity (m/s^2)")
        ("dt", cli::po::value(&cfg.dt), "time step (s); default t_c/200")
        ("duration", cli::po::value(&cfg.duration)->default_value(cfg.duration), "simulated time (s)")
        ("tolerance", cli::po::value(&cfg.tolerance)->default_value(cfg.tolerance),
         "settled when |force/weight - 1| stays below this")
        ("sample-every", cli::po::value(&cfg.sample_every)->default_value(10), "history: every n-th step")
        ("out", cli::po::value(&out)->default_value(out), "output folder");
    cli::VtkConfig vtk_cfg;
    cli::add_vtk_options(d, vtk_cfg);
    cli::add_contact_options(d, cfg.spec, false);
    cli::Control control("bead_on_plane", SelectedModel::name, {1000000000, 86400.0});
    control.add_options(d);
    if (!control.parse(argc, argv, d)) return 0;

    VtkOutput vtk = cli::vtk_output(vtk_cfg, out);
    control.attach(vtk);
    cli::Stopwatch clock;
    const auto r = bead_on_plane::run<SelectedModel>(cfg, control);
    const double seconds = clock.seconds();
    const double mg = cfg.mass * cfg.g;
    nlohmann::json j{{"model", SelectedModel::name}, {"case", "bead_on_plane"},
                     {"parameters", cli::spec_json(cfg.spec, false)}, {"mass", cfg.mass},
                     {"radius", cfg.radius}, {"gravity", cfg.g}, {"dt", r.dt},
                     {"duration", cfg.duration}, {"tolerance", cfg.tolerance},
                     {"settled", r.settled},
                     {"t_e", r.settled ? nlohmann::json(r.t_e) : nlohmann::json(nullptr)},
                     {"final_overlap", r.final_overlap},
                     {"final_force_over_weight", r.final_force_over_weight},
                     {"late_mean_overlap", r.late_mean_overlap},
                     {"late_overlap_range", r.late_overlap_range},
                     {"late_force_range_over_weight", r.late_force_range},
                     {"reversals", r.reversals}, {"clamped_unloadings", r.clamped},
                     {"energy_balance_error", r.energy_balance_error}};
    // What the derivations predict (README, "The bead on a plane").
    if constexpr (std::is_same_v<SelectedModel, Viscoelastic>) {
      const auto p = Viscoelastic::Params::calibrate(cfg.spec, false);
      j["predicted_overlap"] = mg / (p.kn * cfg.mass);
    } else if constexpr (std::is_same_v<SelectedModel, Walton>) {
      const auto p = Walton::Params::calibrate(cfg.spec, false);
      const double k1 = p.k1n * cfg.mass, k2 = p.k2n * cfg.mass;
      j["predicted_overlap_max"] = 2 * mg / k1;
      j["predicted_overlap_min"] = 2 * mg / k1 - 2 * mg / k2;
    }
    cli::add_run_cost(j, r.steps, seconds, vtk);
    const auto dir = cli::output_dir(out);
    cli::write_json(dir / "summary.json", j);
    std::ostringstream csv;
    csv.precision(12);
    csv << "time,overlap,force\n";
    for (const auto& s : r.history) csv << s.time << "," << s.overlap << "," << s.force << "\n";
    cli::write_file_atomic(dir / "overlap.csv", csv.str());
    std::cout << SelectedModel::name << ": " << (r.settled ? "settled at t_e = " + fmt(r.t_e) + " s" : std::string("not settled"))
              << ", final overlap " << r.final_overlap << " m, force/weight " << r.final_force_over_weight << "\n";
    control.finish();
    return 0;
  });
}
