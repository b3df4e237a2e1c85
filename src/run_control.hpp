// Robust runs (issue 10): what every case binary does around its loop, in one place.
//
//   cli::Control control("column", SelectedModel::name, {max_steps, max_wall_seconds});
//   control.add_options(d);                        // --config, --overwrite, limits, restarts
//   if (!control.parse(argc, argv, d)) return 0;   // command line > --config > restart file
//   control.attach(vtk);
//   case::run<Model>(cfg, control);                // the case's hook: control(sim) per step
//   ... write the results ...
//   control.finish();
//
// The hook, called once before the first step and after every step:
//  - first call: refuse an output folder another run holds (lock_out); on --restart, load the
//    state (simulator, the case's own running state given by keep(), the ParaView
//    collections); otherwise refuse parameters whose overlaps the positions cannot resolve,
//    and an output folder holding an earlier run's results without --overwrite. Then write
//    OUT/config.ini (the resolved configuration: --config OUT/config.ini reproduces the run)
//    and OUT/provenance.json (program, model, version, git commit, command line of each
//    session), and catch SIGINT and SIGTERM.
//  - every call: the ParaView frame; a checkpoint every --checkpoint-every steps; on a signal, or
//    at --max-steps or --max-wall-seconds, a checkpoint and a last frame, then the run stops
//    with its own exit status (resumable with --restart OUT/checkpoint.h5).
// A failure (non-finite state, grains through each other) writes a last frame and the state at
// the failure (OUT/failure.h5, for inspection; not resumable) before the diagnosis is printed.
//
// A case keeps its running state resumable by naming it, before its first hook call:
//   cli::keep(hook, "track", track);   // plain data or vectors of plain data
// and by calling the hook once its own bookkeeping of the step is done.
#pragma once

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <ctime>
#include <filesystem>
#include <functional>
#include <string>
#include <type_traits>
#include <vector>

#include "build_info.hpp"
#include "cli.hpp"
#include "keep.hpp"
#include "restart.hpp"

namespace dem::cli {

struct Limits {
  long max_steps;
  double max_wall_seconds;
  bool resumable = true;  // the case keeps its running state (cli::keep): checkpoints, restarts
  // An output folder holding results is refused without --overwrite; false (benchmark, whose
  // repeats go to one folder): its files are replaced, and there is no --overwrite.
  bool fresh_out = true;
};

namespace detail {
inline volatile std::sig_atomic_t caught_signal = 0;
extern "C" inline void on_signal(int sig) {
  caught_signal = sig;
  std::signal(sig, SIG_DFL);  // a second one ends the program at once
}
inline std::string utc_now() {
  char buf[32];
  const std::time_t t = std::time(nullptr);
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}
template <class T>
concept plain = (std::is_trivially_copy_constructible_v<T> && std::is_trivially_destructible_v<T>) || std::is_same_v<T, Vec3>;
}  // namespace detail

// A restart continues the same run: each option of the resolved configuration `now` but the
// run-control ones must have the file's value (`stored`, the configuration the file was written
// with). An option the file does not name is newer than the file; left at its default (which is
// what the build that wrote it did) it passes, so that a checkpoint outlives the option's
// arrival. Throws the first mismatch.
template <class Defaulted>
void restart_mismatch(const std::string& stored, const std::string& now_text, Defaulted&& defaulted) {
  auto lines = [](const std::string& text) {
    std::vector<std::pair<std::string, std::string>> kv;
    std::istringstream in(text);
    for (std::string l; std::getline(in, l);) {
      const auto eq = l.find(" = ");
      if (l.empty() || l[0] == '#' || eq == std::string::npos) continue;
      kv.emplace_back(l.substr(0, eq), l.substr(eq + 3));
    }
    return kv;
  };
  const auto old = lines(stored), now = lines(now_text);
  for (const auto& entry : now) {
    const std::string& k = entry.first;  // not a structured binding: clang cannot capture one under OpenMP
    const std::string& v = entry.second;
    if (run_control_key(k)) continue;
    auto it = std::find_if(old.begin(), old.end(), [&](const auto& p) { return p.first == k; });
    if (it == old.end() && defaulted(k)) continue;
    const std::string was = it == old.end() ? std::string("(not set)") : it->second;
    if (was != v)
      throw ParameterError("--" + k + " = " + v + " differs from the restart file's: allowed " + was +
                           " (a restart continues the same run; only run-control options may change)");
  }
}

class Control {
 public:
  Control(std::string case_name, std::string model, Limits limits)
      : case_(std::move(case_name)), model_(std::move(model)), limits_(limits) {}
  ~Control() {
    if (lock_fd_ >= 0) ::close(lock_fd_);
  }
  Control(const Control&) = delete;
  Control& operator=(const Control&) = delete;
  std::string program() const { return case_ + "-" + model_; }

  void add_options(po::options_description& d) {
    d.add_options()("config", po::value<std::string>(), "read options from FILE (INI: key = value, long option names; the command line overrides it)");
    if (limits_.fresh_out)
      d.add_options()("overwrite", po::bool_switch(&overwrite_), "write into an output folder that holds an earlier run's results");
    d.add_options()
        ("max-steps", po::value(&max_steps_)->default_value(limits_.max_steps),
         "stop (checkpoint, exit status 4) after this many steps in all, >= 1")
        ("max-wall-seconds", po::value(&max_wall_)->default_value(limits_.max_wall_seconds),
         "stop (checkpoint, exit status 4) after this much wall time in this session (s), > 0")
        ("checkpoint-every", po::value(&checkpoint_every_)->default_value(0),
         "write OUT/checkpoint.h5 every N steps (0: only when stopped by a limit or a signal)")
        ("restart", po::value(&restart_), "continue the run saved in FILE (a checkpoint.h5); its options apply unless given again");
  }

  // Parse the command line, --config and, on --restart, the file's configuration. The file's
  // header, checksum and program are checked here, before anything runs.
  bool parse(int argc, char** argv, po::options_description& d) {
    for (int k = 0; k < argc; ++k) argv_.emplace_back(argv[k]);
    std::string stored;
    auto extra = [&](const po::variables_map& vm) -> std::string {
      if (!vm.count("restart")) return {};
      const std::string file = vm["restart"].as<std::string>();
      const std::string what = "--restart = " + file;
      if (!limits_.resumable) throw ParameterError(what + " is not supported: allowed no --restart (" + program() + " does not support restarts)");
      const restart::Header h = restart::check_file(file, what);
      if (h.scene != case_)
        throw ParameterError(what + " was written by the scene " + h.scene + " (" + h.program + "): allowed a file of " + program());
      if (h.program != program())
        throw ParameterError(what + " was written by " + h.program + ", another model: allowed a file of " + program());
      restart::Reader r(file, what);
      if (r.attribute("status") == "failed")
        throw ParameterError(what + " holds the state at a failure: allowed a checkpoint (OUT/checkpoint.h5)");
      stored = r.attribute("config");
      return stored;
    };
    if (!cli::parse(argc, argv, d, vm_, extra)) return false;
    require(max_steps_ >= 1, "--max-steps", double(max_steps_), "max_steps >= 1");
    require(max_wall_ > 0 && !std::isnan(max_wall_), "--max-wall-seconds", max_wall_, "max_wall_seconds > 0 (s)");
    require(checkpoint_every_ >= 0, "--checkpoint-every", double(checkpoint_every_), "checkpoint_every >= 0 (steps; 0 = off)");
    if (!limits_.resumable) {
      require(checkpoint_every_ == 0, "--checkpoint-every", double(checkpoint_every_), "0 (" + program() + " does not support restarts)");
      if (!restart_.empty()) throw ParameterError("--restart = " + restart_ + " is not supported: allowed no --restart (" + program() + " does not support restarts)");
    }
    out_ = vm_.count("out") ? vm_["out"].as<std::string>() : std::string(".");
    resolved_ = resolved_config(d, vm_);
    if (!restart_.empty())  // the physics must be the file's: only run control may change
      restart_mismatch(stored, resolved_, [&](const std::string& k) { return vm_.count(k) && vm_[k].defaulted(); });
    return true;
  }
  const po::variables_map& options() const { return vm_; }
  const std::string& out() const { return out_; }
  bool restarting() const { return !restart_.empty(); }

  void attach(VtkOutput& vtk) { vtk_ = &vtk; }

  // The case's running state, saved in checkpoints and loaded on --restart.
  template <class T>
  void keep(const std::string& name, T& x) {
    Kept k{name, {}, {}};
    if constexpr (requires { x.data(); x.resize(0); }) {
      using E = std::remove_cvref_t<decltype(*x.data())>;
      static_assert(detail::plain<E>, "keep(): a vector of plain data");
      k.save = [&x] { return std::string(reinterpret_cast<const char*>(x.data()), x.size() * sizeof(E)); };
      k.load = [&x, name](const std::string& b) {
        if (b.size() % sizeof(E) != 0) throw restart::Error("restart file: case state " + name + " has another layout");
        x.resize(b.size() / sizeof(E));
        if (!b.empty()) std::memcpy(static_cast<void*>(x.data()), b.data(), b.size());
      };
    } else {
      static_assert(detail::plain<T>, "keep(): plain data");
      k.save = [&x] { return std::string(reinterpret_cast<const char*>(&x), sizeof(T)); };
      k.load = [&x, name](const std::string& b) {
        if (b.size() != sizeof(T)) throw restart::Error("restart file: case state " + name + " has another layout");
        std::memcpy(static_cast<void*>(&x), b.data(), sizeof(T));
      };
    }
    kept_.push_back(std::move(k));
  }
  // Grains the case adds later (cli::adds_grains): a restart file may hold that many, and the
  // resolution check counts their speed.
  void adds_grains(std::size_t grains, double speed) {
    later_grains_.push_back(grains);
    later_speed_ = std::max(later_speed_, speed);
  }

  template <class Sim>
  void operator()(Sim& sim) {
    if (!started_) start(sim);
    if (vtk_) (*vtk_)(sim);
    last_step_ = sim.steps;
    if (sim.steps == first_step_) return;
    if ((sim.steps & 63) == 0 && !sim.finite()) sim.fail(sim.nonfinite_diagnosis());
    limits(sim, (sim.steps & 15) == 0);
    if (checkpoint_every_ > 0 && sim.steps % checkpoint_every_ == 0) checkpoint(sim, checkpoint_path(), "running");
  }

  // Signals, --max-steps and (if `clock`) --max-wall-seconds: stop the run there. Part of the
  // hook; a loop that calls the hook only once (benchmark) calls this between chunks of steps
  // that end at multiples of 16 steps and at max_steps().
  template <class Sim>
  void limits(Sim& sim, bool clock = true) {
    if (detail::caught_signal != 0) {
      const int sig = detail::caught_signal;
      stop(sim, 128 + sig, std::string(sig == SIGINT ? "SIGINT" : sig == SIGTERM ? "SIGTERM" : "a signal") +
                               " received: stopped after step " + std::to_string(sim.steps));
    }
    if (sim.steps >= max_steps_)
      stop(sim, exit_limit, "--max-steps = " + std::to_string(max_steps_) + " reached at t = " + fmt(sim.time) + " s");
    if (clock && clock_.seconds() > max_wall_)
      stop(sim, exit_limit, "--max-wall-seconds = " + fmt(max_wall_) + " reached after step " + std::to_string(sim.steps));
  }
  long max_steps() const { return max_steps_; }

  // The run ended normally: say so in the provenance (a restart from a checkpoint written at
  // the very last step is then refused: that run is complete).
  void finish() {
    if (!started_) return;
    provenance_["status"] = "complete";
    provenance_["final_step"] = last_step_;
    write_provenance();
    std::signal(SIGINT, SIG_DFL);
    std::signal(SIGTERM, SIG_DFL);
  }

  std::filesystem::path checkpoint_path() const { return std::filesystem::path(out_) / "checkpoint.h5"; }

 private:
  struct Kept {
    std::string name;
    std::function<std::string()> save;
    std::function<void(const std::string&)> load;
  };
  std::string case_, model_;
  Limits limits_;
  po::variables_map vm_;
  std::vector<std::string> argv_;
  std::string out_, resolved_, restart_;
  bool overwrite_ = false, started_ = false;
  long max_steps_ = 0, checkpoint_every_ = 0, first_step_ = 0, last_step_ = 0;
  double max_wall_ = 0;
  VtkOutput* vtk_ = nullptr;
  std::vector<Kept> kept_;
  std::vector<std::size_t> later_grains_;
  double later_speed_ = 0;
  Stopwatch clock_;
  nlohmann::json provenance_;
  int lock_fd_ = -1;  // the output folder's lock (lock_out)

  bool restartable() const { return !kept_.empty(); }

  template <class Sim>
  void start(Sim& sim) {
    namespace fs = std::filesystem;
    const fs::path out(out_);
    if (!restartable()) {
      require(checkpoint_every_ == 0, "--checkpoint-every", double(checkpoint_every_), "0 (" + program() + " does not support restarts)");
      if (!restart_.empty()) throw ParameterError("--restart = " + restart_ + " is not supported: allowed no --restart (" + program() + " does not support restarts)");
    }
    if (!restart_.empty()) {
      lock_out("--restart = " + restart_ + ": its output folder " + out_);
      load(sim);
    } else {
      check_resolution(sim);
      if (fs::exists(out) && !fs::is_directory(out))
        throw ParameterError("--out = " + out_ + " is a file: allowed a folder");
      lock_out("--out = " + out_);
      if (fs::exists(out) && !fs::is_empty(out) && limits_.fresh_out) {
        if (!overwrite_)
          throw ParameterError("--out = " + out_ + " holds an earlier run's results: allowed a new or empty folder, or --overwrite (or --restart " +
                               (out / "checkpoint.h5").string() + " to continue it)");
        // Stale files that would mix with this run's: our own, by name, nothing else.
        for (const char* f : {"checkpoint.h5", "checkpoint.h5.tmp", "failure.h5", "provenance.json", "config.ini"}) fs::remove(out / f);
        if (vtk_ && fs::is_directory(vtk_->dir()))
          for (const auto& e : fs::directory_iterator(vtk_->dir())) {
            const std::string ext = e.path().extension().string();
            if (ext == ".vtu" || ext == ".pvd" || ext == ".tmp") fs::remove(e.path());
          }
      }
    }
    started_ = true;
    first_step_ = sim.steps;
    detail::caught_signal = 0;  // from here on a signal stops the run cleanly
    std::signal(SIGINT, detail::on_signal);
    std::signal(SIGTERM, detail::on_signal);
    write_file_atomic(out / "config.ini", "# " + program() + ", resolved configuration: " + program() +
                                              " --config config.ini reproduces this run\n" + resolved_);
    nlohmann::json session{{"command_line", argv_}, {"started", detail::utc_now()}, {"from_step", sim.steps}};
    if (!restart_.empty()) session["restart_from"] = restart_;
    const fs::path prov = out / "provenance.json";
    if (!restart_.empty() && fs::exists(prov)) {
      try { provenance_ = nlohmann::json::parse(read_text_file(prov.string(), "provenance")); } catch (...) { provenance_ = {}; }
    }
    if (!provenance_.is_object() || provenance_.empty())
      provenance_ = {{"program", program()}, {"case", case_}, {"model", model_}, {"version", build_info::version},
                     {"git_commit", build_info::git_commit}, {"git_dirty", build_info::git_dirty},
                     {"build_type", build_info::build_type}, {"compiler", build_info::compiler}, {"sessions", nlohmann::json::array()}};
    provenance_["sessions"].push_back(session);
    provenance_["status"] = "running";
    write_provenance();
    failure_note() = "";
    sim.on_failure = [this, &sim] {
      failure_note() = "; last frame in " + (vtk_ ? vtk_->dir().string() : out_) + ", state in " +
                       (std::filesystem::path(out_) / "failure.h5").string();
      try {
        if (vtk_) vtk_->write_now(sim);
        checkpoint(sim, std::filesystem::path(out_) / "failure.h5", "failed");
      } catch (const std::exception& e) {
        failure_note() = std::string("; writing the last frame and state failed: ") + e.what();
      }
      provenance_["status"] = "failed";
      try { write_provenance(); } catch (...) {}
    };
  }

  // One run at a time in an output folder. Two would write the same checkpoint's temporary
  // (one truncating what the other is writing) and rename each other's files away: seen as
  // runs dying on a create or a rename (and, our reading, a checkpoint once refused for grain
  // ids that did not agree). An advisory lock on the folder itself, so that nothing is written
  // into it, which the kernel drops when the process ends, however it ends (no stale lock to
  // clear by hand).
  void lock_out(const std::string& what) {
    std::filesystem::create_directories(out_);
    lock_fd_ = ::open(out_.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (lock_fd_ < 0) throw ParameterError(what + " cannot be opened: allowed a folder this run can read");
    // Only a lock held elsewhere refuses: a file system without flock (some cluster mounts
    // answer ENOLCK or EINVAL) runs unguarded, as before.
    if (::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0 && errno == EWOULDBLOCK)
      throw ParameterError(what + " is in use by another run: allowed a folder no other run is writing into");
  }

  void write_provenance() { write_json(std::filesystem::path(out_) / "provenance.json", provenance_); }

  // Overlaps of size delta = max(V t_c/pi, g (t_c/pi)^2) (V the largest speed at the start, g
  // gravity: a collision's and a resting contact's) must span 2^16 units in the last place of
  // the coordinates, and a step's displacement V dt 2^6 of them: below that the positions
  // cannot resolve the contacts (at --t-c 1e-20 a grain does not move at all).
  template <class Sim>
  void check_resolution(const Sim& sim) const {
    if (!vm_.count("t-c")) return;
    const double t_c = vm_["t-c"].as<double>();
    const auto& p = sim.particles;
    double X = 0, V = later_speed_;
    for (std::size_t k = 0; k < p.size(); ++k) {
      X = std::max(X, p.x[k].cwiseAbs().maxCoeff() + p.R[k]);
      V = std::max(V, p.v[k].norm());
    }
    for (const auto& w : sim.walls) X = std::max(X, w.point.cwiseAbs().maxCoeff());
    const double g = sim.gravity.norm(), ulp = X * std::ldexp(1.0, -52);
    if (ulp == 0 || (V == 0 && g == 0)) return;
    const double need = std::ldexp(ulp, 16), tau = t_c / pi;
    const double delta = std::max(V * tau, g * tau * tau);
    if (!(delta >= need)) {
      const double t_min = pi * std::min(V > 0 ? need / V : HUGE_VAL, g > 0 ? std::sqrt(need / g) : HUGE_VAL);
      require(false, "--t-c", t_c, "t_c >= " + fmt(t_min) + " s (overlaps ~" + fmt(delta) + " m cannot be resolved by coordinates of magnitude " +
                                        fmt(X) + " m: they need 2^16 ulps, " + fmt(need) + " m)");
    }
    if (V > 0 && !(V * sim.dt >= std::ldexp(ulp, 6)))
      require(false, "--dt", sim.dt, "dt >= " + fmt(std::ldexp(ulp, 6) / V) + " s (a step must move the fastest grain by 2^6 ulps of its coordinates)");
  }

  template <class Sim>
  [[noreturn]] void stop(Sim& sim, int status, const std::string& why) {
    std::string msg = why;
    if (restartable()) {
      checkpoint(sim, checkpoint_path(), "running");
      msg += "; state saved, resume with --restart " + checkpoint_path().string();
    }
    if (vtk_) vtk_->write_now(sim);
    provenance_["status"] = status == exit_limit ? "limit" : "interrupted";
    provenance_["stopped_at_step"] = sim.steps;
    write_provenance();
    throw Stop{status, msg};
  }

  // The restart file, written to a temporary and renamed: a crash while writing leaves the
  // previous one.
  template <class Sim>
  void checkpoint(Sim& sim, const std::filesystem::path& path, const std::string& status) {
    const std::filesystem::path tmp = path.string() + ".tmp";
    {
      restart::Writer w(tmp);
      w.attribute("format", "granular-dem restart");
      w.attribute("format_version", std::to_string(restart::format_version));
      w.attribute("program", program());
      w.attribute("model", model_);
      w.attribute("scene", case_);
      w.attribute("config", resolved_);
      w.attribute("git_commit", build_info::git_commit);
      w.attribute("written", detail::utc_now());
      w.attribute("status", status);
      w.attribute("step", std::to_string(sim.steps));
      sim.visit_state(w);
      for (const Kept& k : kept_) w.bytes("case/" + k.name, k.save());
      const auto lists = vtk_ ? vtk_->frame_lists() : std::array<VtkOutput::FrameList, 3>{};
      for (int s = 0; s < 3; ++s) {
        std::vector<double> t;
        std::string names;
        for (const auto& [time, f] : lists[s]) { t.push_back(time); names += f + "\n"; }
        const std::string g = std::string("vtk/") + (s == 0 ? "particles" : s == 1 ? "contacts" : "walls");
        w(g + "_times", t);
        w.bytes(g + "_files", names);
      }
      w.close();
    }
    restart::stamp(tmp, program(), case_);
    std::filesystem::rename(tmp, path);
  }

  template <class Sim>
  void load(Sim& sim) {
    const std::string what = "--restart = " + restart_;
    restart::Reader r(restart_, what);
    const long step = std::stol(r.attribute("step"));
    // Else the run would take a step past its limit and save that as the limit's checkpoint.
    if (step >= max_steps_)
      throw ParameterError("--max-steps = " + std::to_string(max_steps_) + " is out of range: allowed more than the " +
                           std::to_string(step) + " steps the restart file has run");
    // A checkpoint written at the step the run ended: the run is complete.
    const auto prov = std::filesystem::path(out_) / "provenance.json";
    if (std::filesystem::exists(prov)) {
      try {
        const auto j = nlohmann::json::parse(read_text_file(prov.string(), "provenance"));
        if (j.value("status", "") == "complete" && j.value("final_step", -1L) == step)
          throw ParameterError(what + " was written at step " + std::to_string(step) +
                               ", where the run ended: allowed a checkpoint of an unfinished run");
      } catch (const nlohmann::json::exception&) {}
    }
    const std::size_t grains = sim.particles.size();
    sim.visit_state(r);
    if (sim.particles.size() != grains &&
        std::find(later_grains_.begin(), later_grains_.end(), sim.particles.size()) == later_grains_.end())
      throw restart::Error(what + " holds " + std::to_string(sim.particles.size()) + " grains, this configuration " +
                           std::to_string(grains) + ": allowed a file of the same scene");
    for (const Kept& k : kept_) k.load(r.bytes("case/" + k.name));
    std::array<VtkOutput::FrameList, 3> lists;
    for (int s = 0; s < 3; ++s) {
      const std::string g = std::string("vtk/") + (s == 0 ? "particles" : s == 1 ? "contacts" : "walls");
      std::vector<double> t;
      r(g + "_times", t);
      std::istringstream names(r.bytes(g + "_files"));
      std::string f;
      for (double time : t) {
        if (!std::getline(names, f)) throw restart::Error(what + ": the ParaView frame lists do not match");
        lists[s].emplace_back(time, f);
      }
    }
    if (vtk_) vtk_->resume(lists, sim.steps);
  }
};

}  // namespace dem::cli
