// collision-<model>: one collision, measured (see collision.hpp). Example:
//   build/bin/collision-pournin --speed 0.2 --angle 30 --wall --out out/collision
#include <iostream>

#include "../../src/run_control.hpp"
#include "collision.hpp"
#include "selected_model.hpp"

int main(int argc, char** argv) {
  using namespace dem;
  return cli::run([&] {
    collision::Config cfg;
    std::string out = "out/collision", integrator = "event", tensile = "keep";
    int phases = 0;
    cli::po::options_description d("collision-" + std::string(SelectedModel::name) + " options");
    d.add_options()("help,h", "this help")
        ("speed", cli::po::value(&cfg.speed)->default_value(cfg.speed), "relative speed (m/s), > 0")
        ("angle", cli::po::value(&cfg.angle_deg)->default_value(cfg.angle_deg),
         "impact angle from the normal (degrees), 0 <= angle < 90")
        ("wall", cli::po::bool_switch(&cfg.wall), "grain against a wall instead of a grain")
        ("radius", cli::po::value(&cfg.radius)->default_value(cfg.radius), "grain radius (m)")
        ("density", cli::po::value(&cfg.density)->default_value(cfg.density), "grain density (kg/m^3)")
        ("dt", cli::po::value(&cfg.dt), "time step (s); default t_c/200")
        ("touch-phase", cli::po::value(&cfg.touch_phase)->default_value(cfg.touch_phase),
         "where first touch falls within a step, 0 <= phase < 1")
        ("integrator", cli::po::value(&integrator)->default_value(integrator),
         "event (default: event-aware velocity Verlet, src/integrator.hpp) or verlet (plain velocity Verlet)")
        ("phases", cli::po::value(&phases)->default_value(0),
         "also run K event phases (0: none): dt_j = t_c/(t_c/dt + j/K), first touch at the fraction "
         "frac(0.5 + 0.618 j) of a step, j = 0..K-1; summary key `phases` (cases/accuracy)")
        ("tensile", cli::po::value(&tensile)->default_value(tensile),
         "viscoelastic: keep (default: Eq. 10 as written, tensile at the end of a contact), clamp (no tensile "
         "force, Eq. 22's coefficients, as LAMMPS's limit_damping: e_n = 0.90203 for 0.9) or clamp-calibrated "
         "(no tensile force, recalibrated to e_n and t_c; e_n > 0.1353)")
        ("allow-large-dt", cli::po::bool_switch(&cfg.allow_large_dt),
         "run a --dt beyond the limit (a warning gives the factor): stability studies only")
        ("out", cli::po::value(&out)->default_value(out), "output folder");
    cli::VtkConfig vtk_cfg;
    cli::add_vtk_options(d, vtk_cfg);
    cli::add_contact_options(d, cfg.spec, true);
    cli::Control control("collision", SelectedModel::name, {10000000, 3600.0});
    control.add_options(d);
    if (!control.parse(argc, argv, d)) return 0;
    cli::require_choice("--integrator", integrator, {"verlet", "event"});
    cfg.spec.tensile = cli::tensile_choice(tensile, SelectedModel::name);
    require(phases >= 0 && phases <= 1024, "--phases", phases, "0 <= phases <= 1024");
    auto run_one = [&](const collision::Config& c, auto& hook) {
      return integrator == "event" ? collision::run<SelectedModel, EventVerlet>(c, hook)
                                   : collision::run<SelectedModel, VelocityVerlet>(c, hook);
    };

    VtkOutput vtk = cli::vtk_output(vtk_cfg, out);
    control.attach(vtk);
    cli::Stopwatch clock;
    const collision::Result r = run_one(cfg, control);  // validates first
    const double seconds = clock.seconds();
    // The phase set, in this process (a process launch costs more than a collision).
    nlohmann::json phase_runs = nlohmann::json::array();
    for (int k = 0; k < phases; ++k) {
      collision::Config c = cfg;
      c.dt = cfg.spec.t_c / (cfg.spec.t_c / r.dt + double(k) / phases);
      c.touch_phase = std::fmod(0.5 + 0.6180339887498949 * k, 1.0);
      NoHook none;
      cli::Stopwatch each;
      const collision::Result q = run_one(c, none);
      phase_runs.push_back({{"dt", q.dt}, {"touch_phase", c.touch_phase}, {"e_n", q.e_n}, {"e_t", q.e_t},
                            {"t_c", q.t_c}, {"steps", q.steps}, {"wall_seconds", each.seconds()}});
    }
    nlohmann::json j{{"model", SelectedModel::name},
                     {"case", "collision"},
                     {"parameters", cli::spec_json(cfg.spec, true)},
                     {"speed", cfg.speed},
                     {"angle", cfg.angle_deg},
                     {"wall", cfg.wall},
                     {"dt", r.dt},
                     {"touch_phase", cfg.touch_phase},
                     {"integrator", integrator},
                     {"tensile", tensile},
                     {"e_n", r.e_n},
                     {"e_t", r.e_t},
                     {"t_c", r.t_c},
                     {"t_start", r.t_start},
                     {"overlap_duration", r.overlap_duration},
                     {"max_overlap", r.max_overlap},
                     {"normal_work_in", r.normal.work_in},
                     {"normal_work_returned", r.normal.work_returned},
                     {"normal_dissipated", r.normal.dissipated()},
                     {"tangential_work_in", r.tangential.work_in},
                     {"tangential_work_returned", r.tangential.work_returned},
                     {"tangential_dissipated", r.tangential.dissipated()},
                     {"slid", r.slid},
                     {"contact_velocity_in", {{"normal", r.vc_n_in}, {"tangential", r.vc_t_in}}},
                     {"contact_velocity_out", {{"normal", r.vc_n_out}, {"tangential", r.vc_t_out}}}};
    // Spin after the contact, per grain (rad/s; x along the line of centres at the start, the
    // plane of motion x-y): a grain's rebound spin, which e_t alone does not give.
    j["omega_out"] = nlohmann::json::array();
    for (int k = 0; k < r.grains; ++k) j["omega_out"].push_back({r.omega_out[k][0], r.omega_out[k][1], r.omega_out[k][2]});
    cli::add_run_cost(j, r.steps, seconds, vtk);
    if (phases > 0) j["phases"] = phase_runs;
    const auto dir = cli::output_dir(out);
    cli::write_json(dir / "summary.json", j);
    std::cout << "e_n = " << r.e_n << "  e_t = " << r.e_t << "  t_c = " << r.t_c << " s  ("
              << r.steps << " steps, " << seconds << " s)\n";
    control.finish();
    return 0;
  });
}
