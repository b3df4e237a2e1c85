// Command line and output helpers shared by the case programs. Every bad input ends in one
// line "error: ..." naming the option and its allowed range, exit status 2, and nothing
// written: cases validate everything before they create or touch their output folder.
#pragma once

#include <boost/program_options.hpp>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <algorithm>
#include <iostream>
#include <string>

#include "../models/common.hpp"
#include "simulator.hpp"
#include "vtk_output.hpp"

namespace dem::cli {

namespace po = boost::program_options;

// The calibration options of Sec. III, shared by every case and model.
inline void add_contact_options(po::options_description& d, ContactSpec& s, bool tangential) {
  d.add_options()
      ("e-n", po::value(&s.e_n)->default_value(s.e_n), "normal restitution e_n, 0 < e_n <= 1")
      ("t-c", po::value(&s.t_c)->default_value(s.t_c), "single-contact duration t_c (s), > 0")
      ("alpha", po::value(&s.alpha)->default_value(s.alpha),
       "paper's model: k(2b)/k(1), 0 < alpha <= e_n^2 (ignored by the other models)");
  if (tangential)
    d.add_options()
        ("e-t", po::value(&s.e_t)->default_value(s.e_t), "tangential restitution e_t, 0 < e_t <= 1")
        ("mu", po::value(&s.mu)->default_value(s.mu), "Coulomb friction mu >= 0, or inf (sticky)")
        ("alpha-t", po::value(&s.alpha_t), "paper's model, tangential alpha (default: --alpha)");
}

// ParaView output options, shared by every case.
struct VtkConfig {
  long every = 0;
  bool ascii = false, no_compress = false;
};
inline void add_vtk_options(po::options_description& d, VtkConfig& v) {
  d.add_options()
      ("vtk-every", po::value(&v.every)->default_value(0),
       "write particles/contacts/walls for ParaView every N steps into OUT/vtk (0: off)")
      ("vtk-ascii", po::bool_switch(&v.ascii), "ASCII VTK files (debugging)")
      ("vtk-no-compress", po::bool_switch(&v.no_compress), "no zlib compression");
}
// A string option with a fixed set of values: the one-line error otherwise.
inline void require_choice(const std::string& option, const std::string& value,
                           std::initializer_list<const char*> allowed) {
  std::string list;
  for (const char* a : allowed) {
    if (value == a) return;
    list += (list.empty() ? "" : " | ") + std::string(a);
  }
  throw ParameterError(option + " = " + value + " is out of range: allowed " + list);
}
// --tensile keep | clamp | clamp-calibrated; only the viscoelastic force can be tensile.
inline Tensile tensile_choice(const std::string& value, const std::string& model) {
  require_choice("--tensile", value, {"keep", "clamp", "clamp-calibrated"});
  if (value != "keep" && model != "viscoelastic")
    throw ParameterError("--tensile = " + value + " is out of range: allowed keep (" + model +
                         "'s normal force is never tensile)");
  return value == "clamp" ? Tensile::clamp : value == "clamp-calibrated" ? Tensile::clamp_calibrated : Tensile::keep;
}
// The output hook for a validated --vtk-every (files appear only once the run starts).
inline VtkOutput vtk_output(const VtkConfig& v, const std::string& out) {
  require(v.every >= 0, "--vtk-every", double(v.every), "vtk_every >= 0 (steps; 0 = off)");
  return VtkOutput(std::filesystem::path(out) / "vtk", v.every, {v.ascii, !v.no_compress});
}
// What every summary reports of the run's cost.
inline void add_run_cost(nlohmann::json& j, long steps, double seconds, const VtkOutput& vtk) {
  j["steps"] = steps;
  j["wall_seconds"] = seconds;
  j["vtk_frames"] = vtk.frames();
  j["vtk_seconds"] = vtk.seconds();
  j["vtk_fraction"] = vtk.seconds() / seconds;
}

inline nlohmann::json spec_json(const ContactSpec& s, bool tangential) {
  nlohmann::json j{{"e_n", s.e_n}, {"t_c", s.t_c}, {"alpha", s.alpha}};
  if (tangential) {
    j["e_t"] = s.e_t;
    j["mu"] = std::isinf(s.mu) ? nlohmann::json("inf") : nlohmann::json(s.mu);
    j["alpha_t"] = std::isnan(s.alpha_t) ? s.alpha : s.alpha_t;
  }
  return j;
}

// --- Options from the command line and config files (issue 10) ----------------------------
// Sources in priority order: the command line, then --config FILE (Boost.Program_options' INI
// syntax, `key = value`, the long option names), then (on --restart) the configuration stored
// in the restart file. Each source is stored option by option, so a bad value is reported with
// its key and the source; a key given twice in one source is refused (across sources the
// earlier one wins: the command line overrides the file).

// A run that stops before its end with an exit status of its own (limits, signals).
struct Stop {
  int status;
  std::string message;
};
// Exit statuses (README, "Robust runs").
inline constexpr int exit_bad_input = 2, exit_failure = 3, exit_limit = 4;
// Said after a run failure's diagnosis: where the last frame and the state were written.
inline std::string& failure_note() {
  static std::string note;
  return note;
}

inline std::string value_text(const boost::any& a) {
  char buf[64];
  if (const double* d = boost::any_cast<double>(&a)) { std::snprintf(buf, sizeof buf, "%.17g", *d); return buf; }
  if (const int* i = boost::any_cast<int>(&a)) return std::to_string(*i);
  if (const long* l = boost::any_cast<long>(&a)) return std::to_string(*l);
  if (const unsigned* u = boost::any_cast<unsigned>(&a)) return std::to_string(*u);
  if (const unsigned long* u = boost::any_cast<unsigned long>(&a)) return std::to_string(*u);
  if (const bool* b = boost::any_cast<bool>(&a)) return *b ? "true" : "false";
  if (const std::string* s = boost::any_cast<std::string>(&a)) return *s;
  throw std::logic_error("an option of a type the config writer does not know");
}

// The options that steer a run but not its physics: they may differ between a run and its
// restart.
inline bool run_control_key(const std::string& k) {
  static const char* keys[] = {"config", "restart", "overwrite", "checkpoint-every", "max-steps",
                               "max-wall-seconds", "quiet", "threads", "help"};
  return std::find_if(std::begin(keys), std::end(keys), [&](const char* x) { return k == x; }) != std::end(keys);
}

// Every option with its value, as a config file that reproduces the run (--config FILE).
inline std::string resolved_config(const po::options_description& d, const po::variables_map& vm) {
  std::ostringstream s;
  for (const auto& o : d.options()) {
    const std::string& k = o->long_name();
    if (k == "help" || k == "config" || k == "restart" || k == "overwrite") continue;
    if (vm.count(k)) s << k << " = " << value_text(vm[k].value()) << "\n";
    else s << "# " << k << " not set: " << o->description() << "\n";
  }
  return s.str();
}

inline void store_source(const po::parsed_options& parsed, const po::options_description& d,
                         po::variables_map& vm, const std::string& where) {
  std::vector<std::string> seen;
  for (const auto& o : parsed.options) {
    const std::string& key = o.string_key;
    if (key.empty())
      throw ParameterError("'" + (o.original_tokens.empty() ? std::string() : o.original_tokens[0]) +
                           "' is not an option" + where + ": allowed --key value pairs (see --help)");
    if (std::find(seen.begin(), seen.end(), key) != seen.end())
      throw ParameterError("--" + key + " is given twice" + where + ": allowed once (the command line overrides --config)");
    seen.push_back(key);
    po::parsed_options one(&d);
    one.options.push_back(o);
    try {
      po::store(one, vm);
    } catch (const po::error&) {
      const std::string v = o.value.empty() ? std::string() : o.value[0];
      const auto* od = d.find_nothrow(key, false);
      const bool flag = od && od->semantic()->max_tokens() == 0;
      const std::string allowed = flag ? "true or false" : od ? od->description() : "see --help";
      if (v.empty()) throw ParameterError("--" + key + " has no value" + where + ": allowed " + allowed);
      throw ParameterError("--" + key + " = " + v + " is malformed" + where + ": allowed " + allowed);
    }
  }
}

// A config file as a source of options.
inline po::parsed_options parse_config_text(const std::string& text, const po::options_description& d,
                                            const std::string& where) {
  std::istringstream in(text);
  try {
    return po::parse_config_file(in, d, false);
  } catch (const po::unknown_option& e) {
    throw ParameterError(e.get_option_name() + " is unknown" + where + ": allowed the options of --help");
  } catch (const po::error& e) {
    throw ParameterError(std::string(e.what()) + where + ": allowed `key = value` lines of the options of --help, # comments");
  }
}

inline std::string read_text_file(const std::string& file, const char* option) {
  std::ifstream f(file, std::ios::binary);
  if (!f || std::filesystem::is_directory(file))
    throw ParameterError(std::string(option) + " = " + file + " cannot be read: allowed a readable file");
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

// Command line, then --config FILE, then `extra` (a restart file's configuration, lowest).
// Returns false when --help was asked (usage printed). --dt, where a case has it, must be > 0
// when given (omitting it selects the case's default).
inline bool parse(int argc, char** argv, po::options_description& d, po::variables_map& vm,
                  const std::function<std::string(const po::variables_map&)>& extra = {}) {
  if (!d.find_nothrow("config", false))
    d.add_options()("config", po::value<std::string>(), "read options from FILE (INI: key = value; the command line overrides it)");
  po::parsed_options cl(&d);
  try {
    cl = po::command_line_parser(argc, argv).options(d).run();
  } catch (const po::unknown_option& e) {
    throw ParameterError(e.get_option_name() + " is unknown: allowed the options of --help");
  } catch (const po::invalid_command_line_syntax& e) {
    const std::string name = e.get_option_name();
    const auto* od = d.find_nothrow(name.substr(std::min(name.find_first_not_of('-'), name.size())), false);
    throw ParameterError(name + " has no value: allowed " + (od ? od->description() : std::string("see --help")));
  } catch (const po::error& e) {
    throw ParameterError(std::string(e.what()) + ": allowed the options of --help");
  }
  store_source(cl, d, vm, "");
  if (vm.count("help")) {
    std::cout << d << "\n";
    return false;
  }
  if (vm.count("config")) {
    const std::string file = vm["config"].as<std::string>();
    const std::string where = " in --config " + file;
    const po::parsed_options cf = parse_config_text(read_text_file(file, "--config"), d, where);
    for (const auto& o : cf.options)
      if (o.string_key == "config" || o.string_key == "restart")
        throw ParameterError("--" + o.string_key + where + " is not allowed in a config file: allowed on the command line only");
    store_source(cf, d, vm, where);
  }
  if (extra) {
    const std::string text = extra(vm);
    if (!text.empty()) store_source(parse_config_text(text, d, " in the restart file"), d, vm, " in the restart file");
  }
  po::notify(vm);
  if (vm.count("dt") && !vm["dt"].defaulted()) {
    const double dt = vm["dt"].as<double>();
    require(std::isfinite(dt) && dt > 0, "--dt", dt, "dt > 0 (s); leave --dt out for the case's default, a fraction of t_c");
  }
  return true;
}
inline bool parse(int argc, char** argv, po::options_description& d) {
  po::variables_map vm;
  return parse(argc, argv, d, vm);
}

// Run a case body, turning every failure into one line on stderr: bad input, exit status 2;
// a run that failed (diagnosis), 3; a run stopped by a limit or a signal, its own status.
template <class Body>
int run(Body&& body) {
  try {
    return body();
  } catch (const Stop& s) {
    std::cerr << s.message << "\n";
    return s.status;
  } catch (const RunFailure& e) {
    std::cerr << "error: " << e.what() << failure_note() << "\n";
    return exit_failure;
  } catch (const po::error& e) {
    std::cerr << "error: " << e.what() << " (see --help)\n";
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
  }
  return exit_bad_input;
}

// Output folder: created if missing; files inside are replaced one by one, never wiped.
inline std::filesystem::path output_dir(const std::string& dir) {
  std::filesystem::path p(dir);
  std::filesystem::create_directories(p);
  return p;
}

// Write through a temporary and rename, so a reader never sees half a file.
inline void write_file_atomic(const std::filesystem::path& path, const std::string& text) {
  const std::filesystem::path tmp = path.string() + ".tmp";
  {
    std::ofstream f(tmp);
    if (!f) throw std::runtime_error("cannot write " + tmp.string());
    f << text;
    if (!f) throw std::runtime_error("cannot write " + tmp.string());
  }
  std::filesystem::rename(tmp, path);
}

inline void write_json(const std::filesystem::path& path, const nlohmann::json& j) {
  write_file_atomic(path, j.dump(2) + "\n");
}

struct Stopwatch {
  std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
  double seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
};

// Progress of a long run on stderr, at most every `interval` seconds of wall time: step,
// simulated time, steps per second, and the time left when the end is known (end_time > 0).
// --quiet turns it off.
class Progress {
 public:
  explicit Progress(bool quiet, double interval = 10.0) : quiet_(quiet), interval_(interval) {}
  void operator()(long step, double time, double end_time = -1.0) {
    if (quiet_ || (step & 255) != 0) return;  // look at the clock only now and then
    const double now = clock_.seconds();
    if (now - last_ < interval_) return;
    const double rate = (step - last_step_) / (now - last_);
    std::fprintf(stderr, "step %ld  t = %.6g s  %.4g steps/s", step, time, rate);
    if (end_time > 0 && time > 0 && step > 0) {
      const double left = (end_time - time) / (time / step) / rate;
      std::fprintf(stderr, "  %.0f s left", std::max(left, 0.0));
    }
    std::fprintf(stderr, "\n");
    last_ = now;
    last_step_ = step;
  }

 private:
  bool quiet_;
  double interval_;
  Stopwatch clock_;
  double last_ = 0;
  long last_step_ = 0;
};
inline void add_quiet_option(po::options_description& d, bool& quiet) {
  d.add_options()("quiet", po::bool_switch(&quiet), "no progress lines on the terminal");
}

}  // namespace dem::cli
