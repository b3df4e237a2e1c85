// Fuzz-style input test (issue 10): mutated config files, command lines and restart files fed
// to the case binaries. Every run must end by itself (no hang: a timeout fails the test), never
// by a signal (no crash), with a known exit status (0 ran, 2 refused with one line "error:",
// 3 diagnosed failure, 4 limit), and a refusal must leave the earlier output unchanged.
// Deterministic (fixed seed). Usage: test_robust_fuzz -- BIN_DIR
#define BOOST_TEST_MODULE robust_fuzz
// GCC 12 warns (-Wrestrict) inside libstdc++'s string concatenation as inlined here: a false
// positive of that compiler (it bounds the copy by sizes near 2^63); nothing here overlaps.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wrestrict"
#endif
#include <boost/test/unit_test.hpp>

#include <algorithm>
#include <random>

#include "robust_util.hpp"

using namespace robust_test;

namespace {

std::mt19937_64 rng(20261216);
std::size_t pick(std::size_t n) { return std::uniform_int_distribution<std::size_t>(0, n - 1)(rng); }

const std::vector<std::string> keys{"beads", "mass", "radius", "v0", "gap", "dt", "record", "out", "vtk-every",
                                    "vtk-ascii", "e-n", "t-c", "alpha", "max-steps", "max-wall-seconds",
                                    "checkpoint-every", "config", "restart", "overwrite", "bogus", "e-t", "mu"};
const std::vector<std::string> values{"0", "-1", "1", "2", "10", "1e-4", "1e-20", "1e300", "-1e300", "nan", "inf",
                                      "-inf", "0.5", "abc", "", "1,2", "1e", "0x10", "99999999999999999999", "true",
                                      "false", "1.5", "-0", "2e-7", " 3 ", "#", "=", "out/x", "\t"};

std::string random_token() {
  switch (pick(4)) {
    case 0: return values[pick(values.size())];
    case 1: return "--" + keys[pick(keys.size())];
    case 2: return keys[pick(keys.size())];
    default: { std::string s(1 + pick(6), ' '); for (char& c : s) c = static_cast<char>(32 + pick(95)); return s; }
  }
}

// The refusal contract: a clean end, one line for a refusal, the earlier run untouched.
int checked = 0;
void check(const Outcome& r, const std::string& what, const std::map<std::string, std::string>& before,
           const fs::path& keep) {
  ++checked;
  BOOST_TEST_CONTEXT(what) {
    BOOST_TEST(!r.timed_out, "hang");
    BOOST_TEST(r.signal == 0, "killed by signal " << r.signal << ": " << r.err);
    BOOST_TEST((r.status == 0 || r.status == 2 || r.status == 3 || r.status == 4), "exit status " << r.status << ": " << r.err);
    if (r.status == 2) {
      BOOST_TEST(r.err_lines() == 1, r.err);
      BOOST_TEST(r.err.rfind("error: ", 0) == 0, r.err);
      BOOST_TEST((snapshot(keep) == before), "a refusal changed the earlier output");
    }
  }
}

}  // namespace

BOOST_AUTO_TEST_CASE(mutated_command_lines_and_config_files) {
  TempDir t("fuzz");
  const fs::path& d = t.path;
  BOOST_TEST_REQUIRE(run("column-pournin", {"--out", "prior", "--beads", "3", "--vtk-every", "500"}, d).status == 0);
  const fs::path keep = d / "prior";
  const auto before = snapshot(keep);
  const std::string base = slurp(keep / "config.ini");
  int counts[5] = {};
  // Every run is bounded by limits given last on the command line (they override the file);
  // runs that pass validation write into their own folder, never into prior.
  auto bounded = [](std::vector<std::string> a, int k) {
    a.insert(a.end(), {"--max-wall-seconds", "3", "--max-steps", "20000", "--out", "run" + std::to_string(k)});
    return a;
  };
  auto attempt = [&](const std::vector<std::string>& args, int k, const std::string& what) {
    const Outcome r = run("column-pournin", bounded(args, k), d, 30);
    check(r, what, before, keep);
    ++counts[std::clamp(r.status, 0, 4)];
  };
  for (int k = 0; k < 70; ++k) {  // command lines: random tokens
    std::vector<std::string> a;
    for (std::size_t n = pick(6); n > 0; --n) a.push_back(random_token());
    const bool last_word = !a.empty() && a.back().rfind("--", 0) == 0;
    if (last_word) a.push_back("1");  // else the limits would become its value
    std::string s;
    for (auto& x : a) s += "[" + x + "] ";
    attempt(a, k, "command line " + s);
  }
  for (int k = 0; k < 70; ++k) {  // config files: the resolved config, mutated
    std::string text = base;
    for (std::size_t n = 1 + pick(3); n > 0; --n) {
      const std::size_t at = text.empty() ? 0 : pick(text.size());
      switch (pick(5)) {
        case 0: if (!text.empty()) text[at] = static_cast<char>(pick(256)); break;            // a byte
        case 1: text.insert(at, random_token()); break;                                         // a token
        case 2: if (!text.empty()) text.erase(at, 1 + pick(8)); break;                          // a cut
        case 3: text += keys[pick(keys.size())] + " = " + values[pick(values.size())] + "\n"; break;  // a line
        default: text.insert(at, "\n"); break;
      }
    }
    const std::string name = "m" + std::to_string(k) + ".ini";
    std::ofstream(d / name, std::ios::binary) << text;
    attempt({"--config", name}, 1000 + k, "config file " + name + ":\n" + text);
  }
  BOOST_TEST_MESSAGE("command lines and config files: " << counts[0] << " ran, " << counts[2] << " refused, "
                                                        << counts[3] << " failed, " << counts[4] << " hit a limit");
  BOOST_TEST(counts[2] > 60);  // most mutations must be refused, a few must still run
  BOOST_TEST(counts[0] + counts[4] > 5);
}

BOOST_AUTO_TEST_CASE(mutated_restart_files) {
  TempDir t("fuzzrst");
  const fs::path& d = t.path;
  BOOST_TEST_REQUIRE(run("collision-walton", {"--out", "part", "--angle", "30", "--max-steps", "150"}, d).status == 4);
  const fs::path keep = d / "part";
  const auto before = snapshot(keep);
  const std::string good = slurp(keep / "checkpoint.h5");
  int refused = 0;
  for (int k = 0; k < 80; ++k) {
    std::string b = good;
    switch (k % 5) {
      case 0: b[pick(512)] ^= static_cast<char>(1 + pick(255)); break;                       // header
      case 1: b[512 + pick(b.size() - 512)] ^= static_cast<char>(1 + pick(255)); break;       // payload
      case 2: b.resize(pick(b.size())); break;                                                  // truncated
      case 3: b.insert(pick(b.size()), std::string(1 + pick(64), static_cast<char>(pick(256)))); break;  // grown
      default: for (int n = 0; n < 16; ++n) b[pick(b.size())] = static_cast<char>(pick(256)); break;    // noise
    }
    const std::string name = "r" + std::to_string(k) + ".h5";
    std::ofstream(d / name, std::ios::binary) << b;
    const Outcome r = run("collision-walton", {"--restart", name}, d, 30);
    check(r, "restart file " + name + " (mutation " + std::to_string(k % 5) + ")", before, keep);
    refused += r.status == 2;
  }
  BOOST_TEST_MESSAGE("restart files: " << refused << " of 80 refused");
  BOOST_TEST(refused == 80);  // every mutation changes a checksummed byte or the length
  BOOST_TEST_MESSAGE("fuzz runs checked: " << checked);
}
