// column-<model>: the bead column of Sec. IV (see column.hpp). Example:
//   build/bin/column-pournin --gap 0 --record 1,4,7,10 --out out/column
#include <fstream>
#include <iostream>
#include <sstream>

#include "../../src/run_control.hpp"
#include "column.hpp"
#include "selected_model.hpp"

namespace {
std::vector<int> parse_list(const std::string& s) {
  std::vector<int> out;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ',')) {
    std::size_t used = 0;
    int k = 0;
    try { k = std::stoi(item, &used); } catch (...) { used = 0; }
    if (used == 0 || used != item.size())
      throw dem::ParameterError("--record = " + s + " is malformed: allowed a comma-separated list of contact indices, e.g. 1,4,7,10");
    out.push_back(k);
  }
  return out;
}
}  // namespace

int main(int argc, char** argv) {
  using namespace dem;
  return cli::run([&] {
    column::Config cfg;
    std::string out = "out/column", record, integrator = "event", tensile = "keep";
    cli::po::options_description d("column-" + std::string(SelectedModel::name) + " options");
    d.add_options()("help,h", "this help")
        ("beads", cli::po::value(&cfg.beads)->default_value(cfg.beads), "number of beads n >= 1")
        ("mass", cli::po::value(&cfg.mass)->default_value(cfg.mass), "bead mass (kg)")
        ("radius", cli::po::value(&cfg.radius)->default_value(cfg.radius), "bead radius (m)")
        ("v0", cli::po::value(&cfg.v0)->default_value(cfg.v0), "initial velocity v_i < 0 (m/s)")
        ("gap", cli::po::value(&cfg.gap)->default_value(cfg.gap), "initial gap l_i >= 0 (m)")
        ("dt", cli::po::value(&cfg.dt), "time step (s); default t_c/200")
        ("integrator", cli::po::value(&integrator)->default_value(integrator),
         "event (default: event-aware velocity Verlet, src/integrator.hpp) or verlet (plain velocity Verlet)")
        ("tensile", cli::po::value(&tensile)->default_value(tensile),
         "viscoelastic: keep (default: Eq. 10 as written, tensile at the end of a contact), clamp (no tensile "
         "force, Eq. 22's coefficients, as LAMMPS's limit_damping: e_n = 0.90203 for 0.9) or clamp-calibrated "
         "(no tensile force, recalibrated to e_n and t_c; e_n > 0.1353)")
        ("allow-large-dt", cli::po::bool_switch(&cfg.allow_large_dt),
         "run a --dt beyond the limit (a warning gives the factor): stability studies only")
        ("record", cli::po::value(&record), "contacts whose force-overlap path is written, e.g. 1,4,7,10")
        ("out", cli::po::value(&out)->default_value(out), "output folder");
    cli::VtkConfig vtk_cfg;
    cli::add_vtk_options(d, vtk_cfg);
    cli::add_contact_options(d, cfg.spec, false);
    cli::Control control("column", SelectedModel::name, {100000000, 86400.0});
    control.add_options(d);
    if (!control.parse(argc, argv, d)) return 0;
    cli::require_choice("--integrator", integrator, {"verlet", "event"});
    cfg.spec.tensile = cli::tensile_choice(tensile, SelectedModel::name);
    if (!record.empty()) cfg.record = parse_list(record);

    VtkOutput vtk = cli::vtk_output(vtk_cfg, out);
    control.attach(vtk);
    cli::Stopwatch clock;
    const column::Result r = integrator == "event"  // validates before any output
                                 ? column::run<SelectedModel, EventVerlet>(cfg, control)
                                 : column::run<SelectedModel, VelocityVerlet>(cfg, control);
    const double seconds = clock.seconds();

    nlohmann::json contacts = nlohmann::json::array();
    for (const auto& c : r.contacts)
      contacts.push_back({{"index", c.index},
                          {"work_in", c.work_in},
                          {"work_returned", c.work_returned},
                          {"dissipated", c.dissipated},
                          {"net_at_last_unloading", c.net_at_last_unloading},
                          {"dissipated_discrete", c.dissipated_discrete},
                          {"reversals", c.reversals},
                          {"episodes", c.episodes},
                          {"clamped_unloadings", c.clamped_chord + c.clamped_drop},
                          {"clamped_chord", c.clamped_chord},
                          {"clamped_drop", c.clamped_drop},
                          {"capped_unloadings", c.capped}});
    const double ratio = cfg.gap / (-cfg.v0 * cfg.spec.t_c);
    nlohmann::json j{{"model", SelectedModel::name}, {"case", "column"},
                     {"parameters", cli::spec_json(cfg.spec, false)},
                     {"beads", cfg.beads}, {"mass", cfg.mass}, {"radius", cfg.radius},
                     {"v0", cfg.v0}, {"gap", cfg.gap}, {"gap_ratio", ratio}, {"dt", r.dt},
                     {"integrator", integrator},
                     {"tensile", tensile},
                     {"epsilon", r.epsilon}, {"ke_initial", r.ke_initial}, {"ke_final", r.ke_final},
                     {"energy_balance_error", r.energy_balance_error},
                     {"path_balance_error", r.path_balance_error},
                     {"end_time", r.end_time},
                     {"largest_k2a_ratio", r.largest_k2a_ratio},
                     {"smallest_k2a_margin", r.smallest_k2a_margin},
                     {"samples_beyond_k2a_limit", r.samples_beyond_k2a_limit},
                     {"contacts", contacts}};
    cli::add_run_cost(j, r.steps, seconds, vtk);
    const auto dir = cli::output_dir(out);
    cli::write_json(dir / "summary.json", j);
    if (!cfg.record.empty()) {
      std::ostringstream csv;
      csv.precision(12);
      csv << "contact,time,overlap,force\n";
      for (const auto& p : r.paths) csv << p.contact << "," << p.time << "," << p.overlap << "," << p.force << "\n";
      cli::write_file_atomic(dir / "force_overlap.csv", csv.str());
    }
    std::cout << SelectedModel::name << ": epsilon = " << r.epsilon << "  (gap ratio " << ratio
              << ", " << r.steps << " steps, " << seconds << " s)\n";
    control.finish();
    return 0;
  });
}
