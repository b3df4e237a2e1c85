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
#include <algorithm>
#include <iostream>
#include <string>

#include "../models/common.hpp"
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

// Parse; returns false when --help was asked (usage printed).
inline bool parse(int argc, char** argv, const po::options_description& d) {
  po::variables_map vm;
  po::store(po::parse_command_line(argc, argv, d), vm);
  if (vm.count("help")) {
    std::cout << d << "\n";
    return false;
  }
  po::notify(vm);
  return true;
}

// Run a case body, turning every failure into one line on stderr and exit status 2.
template <class Body>
int run(Body&& body) {
  try {
    return body();
  } catch (const po::error& e) {
    std::cerr << "error: " << e.what() << " (see --help)\n";
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
  }
  return 2;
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
