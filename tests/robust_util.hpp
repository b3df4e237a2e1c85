// Shared by test_robust*.cpp: run a case binary as a child process (with a timeout, optionally
// doing something while it runs), and snapshot a folder to prove a refusal left it untouched.
#pragma once

#include <boost/test/unit_test.hpp>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace robust_test {

namespace fs = std::filesystem;

inline std::string bin_dir() {
  const auto& m = boost::unit_test::framework::master_test_suite();
  BOOST_TEST_REQUIRE(m.argc >= 2, "usage: test_robust -- BIN_DIR");
  return fs::absolute(m.argv[m.argc - 1]).string();
}

struct Outcome {
  int status = -1;   // exit status, or -1 when killed by a signal
  int signal = 0;    // the signal that killed it
  bool timed_out = false;
  std::string out, err;
  double seconds = 0;
  int err_lines() const {
    int n = 0;
    for (char c : err) n += c == '\n';
    return n;
  }
};

inline std::string slurp(const fs::path& f) {
  std::ifstream in(f, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Run BIN_DIR/program args... in `cwd`; `during(pid)` is called every 5 ms while it runs
// (return true once done with it).
inline Outcome run(const std::string& program, const std::vector<std::string>& args, const fs::path& cwd,
                   double timeout = 60.0, std::function<bool(pid_t)> during = {}) {
  const fs::path out_file = cwd / ".stdout", err_file = cwd / ".stderr";
  const std::string exe = bin_dir() + "/" + program;
  const auto t0 = std::chrono::steady_clock::now();
  const pid_t pid = fork();
  if (pid == 0) {
    if (chdir(cwd.c_str()) != 0) _exit(127);
    const int o = open(out_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int e = open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(o, 1);
    dup2(e, 2);
    std::vector<char*> av;
    av.push_back(const_cast<char*>(exe.c_str()));
    for (const auto& a : args) av.push_back(const_cast<char*>(a.c_str()));
    av.push_back(nullptr);
    execv(exe.c_str(), av.data());
    _exit(127);
  }
  Outcome r;
  int st = 0;
  bool done_during = !during;
  for (;;) {
    const pid_t w = waitpid(pid, &st, WNOHANG);
    if (w == pid) break;
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (s > timeout) {
      kill(pid, SIGKILL);
      waitpid(pid, &st, 0);
      r.timed_out = true;
      break;
    }
    if (!done_during) done_during = during(pid);
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (WIFEXITED(st)) r.status = WEXITSTATUS(st);
  if (WIFSIGNALED(st)) r.signal = WTERMSIG(st);
  r.out = slurp(out_file);
  r.err = slurp(err_file);
  fs::remove(out_file);
  fs::remove(err_file);
  return r;
}

// Every regular file under dir with its content.
inline std::map<std::string, std::string> snapshot(const fs::path& dir) {
  std::map<std::string, std::string> m;
  if (!fs::exists(dir)) return m;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) m[fs::relative(e.path(), dir).string()] = slurp(e.path());
  return m;
}

// A fresh temporary folder, removed at the end of the test.
struct TempDir {
  fs::path path;
  explicit TempDir(const std::string& tag) {
    path = fs::temp_directory_path() / ("dem_robust_" + tag + "_" + std::to_string(getpid()));
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() { std::error_code ec; fs::remove_all(path, ec); }
};

// summary.json without what depends on the wall clock.
inline std::string summary_without_timing(const fs::path& file) {
  std::istringstream in(slurp(file));
  std::string line, s;
  while (std::getline(in, line))
    if (line.find("seconds") == std::string::npos && line.find("vtk_fraction") == std::string::npos &&
        line.find("per_second") == std::string::npos)
      s += line + "\n";
  return s;
}

}  // namespace robust_test
