// Robust runs (issue 10) through the case binaries: every refusal (message, exit status 2,
// earlier output unchanged), provenance files, bit-for-bit restarts of the column, the
// collision and a 3D frictional deposition at checkpoints that fall mid-contact, restart-file
// refusals, signals, and a failure's diagnosis. Usage: test_robust -- BIN_DIR
#define BOOST_TEST_MODULE robust
#include <boost/test/unit_test.hpp>

#include <sys/file.h>

#include <cmath>
#include <cstring>

#include "../cases/column/column.hpp"
#include "../models/pournin.hpp"
#include "../src/restart.hpp"
#include "../src/run_control.hpp"
#include "robust_util.hpp"

using namespace robust_test;

namespace {

// A refusal: exit status 2, one line "error: ..." containing `what`, and `keep` unchanged.
void expect_refusal(const std::string& program, const std::vector<std::string>& args, const fs::path& cwd,
                    const std::string& what, const fs::path& keep) {
  const auto before = snapshot(keep);
  const Outcome r = run(program, args, cwd);
  BOOST_TEST_CONTEXT(program << " " << [&] { std::string s; for (auto& a : args) s += a + " "; return s; }()) {
    BOOST_TEST(r.status == 2);
    BOOST_TEST(r.err_lines() == 1);
    BOOST_TEST(r.err.rfind("error: ", 0) == 0);
    BOOST_TEST(r.err.find(what) != std::string::npos, "stderr: " << r.err << " expected: " << what);
    BOOST_TEST((snapshot(keep) == before), "the output in " << keep << " changed");
  }
}

void write(const fs::path& f, const std::string& text) { std::ofstream(f, std::ios::binary) << text; }

// Active contacts (grain-grain + grain-wall) held by a restart file.
long active_contacts(const fs::path& file) {
  dem::restart::Reader r(file, file.string());
  long n = 0;
  for (const char* t : {"pairs/on", "wall_contacts/on"}) {
    std::vector<std::uint8_t> on;
    r(t, on);
    for (auto o : on) n += o;
  }
  return n;
}

// Everything two runs wrote must be the same, byte for byte, but the wall-clock fields of the
// summary and the provenance (command lines, dates).
void expect_same_output(const fs::path& a, const fs::path& b) {
  const auto A = snapshot(a), B = snapshot(b);
  int compared = 0;
  for (const auto& [k, v] : A) {
    if (k == "provenance.json" || k == "config.ini" || k.find("checkpoint") != std::string::npos) continue;
    BOOST_TEST_CONTEXT(k) {
      BOOST_TEST_REQUIRE(B.count(k) == 1u);
      if (k == "summary.json") BOOST_TEST(summary_without_timing(a / k) == summary_without_timing(b / k));
      else BOOST_TEST((v == B.at(k)), "differs: " << k);
      ++compared;
    }
  }
  for (const auto& [k, v] : B)
    if (k != "provenance.json" && k != "config.ini" && k.find("checkpoint") == std::string::npos)
      BOOST_TEST(A.count(k) == 1u, "extra file after the restart: " << k);
  BOOST_TEST(compared >= 2);
}

// Stop a run at `stop_at` steps (exit status 4, a checkpoint mid-contact), resume it, and
// compare everything with the uninterrupted run.
void restart_matches(const std::string& program, std::vector<std::string> args, long stop_at, const fs::path& cwd,
                     const std::string& tag) {
  std::vector<std::string> full = args, part = args;
  full.insert(full.end(), {"--out", tag + "_full"});
  part.insert(part.end(), {"--out", tag + "_part", "--max-steps", std::to_string(stop_at)});
  const Outcome f = run(program, full, cwd);
  BOOST_TEST_REQUIRE(f.status == 0, f.err);
  const Outcome p = run(program, part, cwd);
  BOOST_TEST_REQUIRE(p.status == 4, p.err);
  BOOST_TEST(p.err.find("--max-steps = " + std::to_string(stop_at) + " reached") != std::string::npos, p.err);
  const fs::path ck = cwd / (tag + "_part") / "checkpoint.h5";
  BOOST_TEST_REQUIRE(fs::exists(ck));
  const long active = active_contacts(ck);
  BOOST_TEST(active > 0, "the checkpoint should fall mid-contact");
  BOOST_TEST_MESSAGE(tag << ": checkpoint at step " << stop_at << " holds " << active << " active contacts");
  const Outcome r = run(program, {"--restart", (fs::path(tag + "_part") / "checkpoint.h5").string(), "--max-steps", "1000000000"}, cwd);
  BOOST_TEST_REQUIRE(r.status == 0, r.err);
  expect_same_output(cwd / (tag + "_full"), cwd / (tag + "_part"));
}

std::string bytes_of(const fs::path& f) { return slurp(f); }
void put_bytes(const fs::path& f, const std::string& b) { std::ofstream(f, std::ios::binary) << b; }

// Rewrite the header's version field and its checksum (a well-formed file of another version).
void set_version(const fs::path& f, std::uint32_t v) {
  std::string b = bytes_of(f);
  std::memcpy(b.data() + 16, &v, 4);
  dem::restart::Crc64 c;
  c.add(b.data(), 504);
  const std::uint64_t h = c.value();
  std::memcpy(b.data() + 504, &h, 8);
  put_bytes(f, b);
}

// Overwrite a dataset of a restart file in place and stamp the header again: a file whose
// checksum is right but whose content is not (what check_loaded must catch).
template <class T>
void poke(const fs::path& f, const char* dataset, std::size_t index, T value, hid_t type) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const hid_t file = H5Fopen(f.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  BOOST_TEST_REQUIRE(file >= 0);
  const hid_t d = H5Dopen2(file, dataset, H5P_DEFAULT);
  BOOST_TEST_REQUIRE(d >= 0);
  const hid_t s = H5Dget_space(d);
  const hsize_t n = H5Sget_simple_extent_npoints(s);
  std::vector<T> all(n);
  H5Dread(d, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, all.data());
  BOOST_TEST_REQUIRE(index < all.size());
  all[index] = value;
  H5Dwrite(d, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, all.data());
  H5Sclose(s);
  H5Dclose(d);
  H5Fclose(file);
  std::string prog = "column-pournin";
  dem::restart::stamp(f, prog, "column");
}

}  // namespace

BOOST_AUTO_TEST_CASE(input_refusals_leave_earlier_output_alone) {
  TempDir t("refusals");
  const fs::path& d = t.path;
  const Outcome prior = run("column-pournin", {"--out", "prior", "--vtk-every", "1000"}, d);
  BOOST_TEST_REQUIRE(prior.status == 0, prior.err);
  const fs::path keep = d / "prior";
  auto cfg = [&](const std::string& name, const std::string& text) { write(d / name, text); return name; };
  const std::vector<std::string> o{"--out", "prior"};
  auto with = [&](std::vector<std::string> a, bool overwrite = false) {
    a.insert(a.end(), o.begin(), o.end());
    if (overwrite) a.push_back("--overwrite");
    return a;
  };
  // Config files.
  expect_refusal("column-pournin", with({"--config", cfg("a.ini", "e-n = 0.8\nbogus = 1\n")}), d, "bogus is unknown in --config a.ini", keep);
  expect_refusal("column-pournin", with({"--config", cfg("b.ini", "t-c = 1e-4x\n")}), d, "--t-c = 1e-4x is malformed in --config b.ini: allowed single-contact duration", keep);
  expect_refusal("column-pournin", with({"--config", cfg("c.ini", "e-n = 0.8\ne-n = 0.7\n")}), d, "--e-n is given twice in --config c.ini", keep);
  expect_refusal("column-pournin", with({"--config", cfg("d.ini", "e-n =\n")}), d, "--e-n has no value in --config d.ini", keep);
  expect_refusal("column-pournin", with({"--config", cfg("e.ini", "e-n = 1.5\n")}), d, "--e-n = 1.5 is out of range: allowed 0 < e_n <= 1", keep);
  expect_refusal("column-pournin", with({"--config", cfg("f.ini", "e-n 0.8\n")}), d, "allowed `key = value` lines", keep);
  expect_refusal("column-pournin", with({"--config", cfg("g.ini", "restart = x.h5\n")}), d, "--restart in --config g.ini is not allowed", keep);
  expect_refusal("column-pournin", with({"--config", "missing.ini"}), d, "--config = missing.ini cannot be read", keep);
  expect_refusal("column-pournin", with({"--config", cfg("h.ini", "beads = 2.5\n")}), d, "--beads = 2.5 is malformed in --config h.ini", keep);
  // Command line.
  expect_refusal("column-pournin", with({"--e-n", "0.8", "--e-n", "0.7"}), d, "--e-n is given twice", keep);
  expect_refusal("column-pournin", {"--out", "prior", "--e-n"}, d, "--e-n has no value: allowed normal restitution", keep);
  expect_refusal("column-pournin", with({"--beads", "1e3"}), d, "--beads = 1e3 is malformed", keep);
  expect_refusal("column-pournin", with({"--bogus", "1"}), d, "--bogus is unknown", keep);
  expect_refusal("column-pournin", with({"stray"}), d, "'stray' is not an option", keep);
  expect_refusal("column-pournin", with({"--dt", "0"}), d, "--dt = 0 is out of range: allowed dt > 0", keep);
  expect_refusal("collision-walton", with({"--dt", "-0"}), d, "--dt = -0 is out of range", keep);
  expect_refusal("column-pournin", with({"--max-steps", "0"}), d, "--max-steps = 0 is out of range", keep);
  expect_refusal("column-pournin", with({"--max-wall-seconds", "-1"}), d, "--max-wall-seconds = -1 is out of range", keep);
  expect_refusal("column-pournin", with({"--checkpoint-every", "-5"}), d, "--checkpoint-every = -5 is out of range", keep);
  // Overlaps the positions cannot resolve: refused even with --overwrite, nothing touched.
  expect_refusal("column-pournin", with({"--t-c", "1e-20"}, true), d, "--t-c = 1e-20 is out of range: allowed t_c >= ", keep);
  expect_refusal("deposition-walton", with({"--t-c", "1e-18", "--grains", "20"}, true), d, "--t-c = 1e-18 is out of range", keep);
  expect_refusal("column-pournin", with({"--dt", "1e-30"}, true), d, "--dt = 1e-30 is out of range: allowed dt >= ", keep);
  // An earlier run's folder.
  expect_refusal("column-pournin", with({}), d, "--out = prior holds an earlier run's results: allowed a new or empty folder, or --overwrite", keep);
  // --overwrite does overwrite.
  const Outcome again = run("column-pournin", with({"--e-n", "0.8"}, true), d);
  BOOST_TEST(again.status == 0, again.err);
  BOOST_TEST(slurp(keep / "config.ini").find("e-n = 0.80000000000000004") != std::string::npos);
}

BOOST_AUTO_TEST_CASE(provenance_and_resolved_config_reproduce_the_run) {
  TempDir t("provenance");
  const fs::path& d = t.path;
  write(d / "base.ini", "# a comment\ne-n = 0.5\nbeads = 4\ngap = 1e-4\n");
  const Outcome a = run("column-walton", {"--config", "base.ini", "--e-n", "0.7", "--out", "a"}, d);  // the command line wins
  BOOST_TEST_REQUIRE(a.status == 0, a.err);
  const std::string ini = slurp(d / "a/config.ini");
  BOOST_TEST(ini.find("e-n = 0.69999999999999996") != std::string::npos, ini);
  BOOST_TEST(ini.find("beads = 4") != std::string::npos);
  const std::string prov = slurp(d / "a/provenance.json");
  for (const char* k : {"\"program\": \"column-walton\"", "\"model\": \"walton\"", "\"git_commit\"", "\"version\"",
                        "\"command_line\"", "\"--config\"", "\"status\": \"complete\""})
    BOOST_TEST(prov.find(k) != std::string::npos, "provenance lacks " << k);
  // The resolved configuration alone reproduces the run, bit for bit.
  const Outcome b = run("column-walton", {"--config", "a/config.ini", "--out", "b"}, d);
  BOOST_TEST_REQUIRE(b.status == 0, b.err);
  BOOST_TEST(summary_without_timing(d / "a/summary.json") == summary_without_timing(d / "b/summary.json"));
}

BOOST_AUTO_TEST_CASE(column_restart_is_bitwise) {
  TempDir t("column");
  restart_matches("column-pournin", {"--record", "1,4,10", "--vtk-every", "100"}, 1550, t.path, "col");
}

BOOST_AUTO_TEST_CASE(collision_restart_is_bitwise) {
  TempDir t("collision");
  restart_matches("collision-walton", {"--angle", "40", "--vtk-every", "7"}, 150, t.path, "pair");
  restart_matches("collision-pournin", {"--angle", "60", "--wall", "--mu", "0.2", "--vtk-every", "7"}, 160, t.path, "wall");
}

BOOST_AUTO_TEST_CASE(bead_on_plane_restart_is_bitwise) {
  TempDir t("bead");
  // The bead rests on the plane from the first step on: every checkpoint is mid-contact; the
  // paper's model is on a reloading branch with its knee and counters in the record.
  restart_matches("bead_on_plane-pournin", {"--duration", "0.01", "--sample-every", "7", "--vtk-every", "1000"}, 12345,
                  t.path, "bead");
}

namespace {
// A small bed for the impact (cases/impact): two layers of 8 x 8 grains of 0.96 mm, the
// upper one in the hollows of the lower, 0.1 um above touching (in contact from step ~70 on),
// periodic over 8 mm x 8 mm; `bad` moves one upper grain into its neighbour (more
// than 20 % of a radius of overlap: 0.54 R) or makes one grain so small that its mass is 0 (its motion
// becomes non-finite).
void write_small_bed(const fs::path& f, const std::string& bad = "") {
  const double s = 1e-3, d = 0.96e-3, R = d / 2, h = std::sqrt(d * d - 0.5 * s * s);
  std::ostringstream o;
  o.precision(17);
  o << "impact test bed\n\n128 atoms\n1 atom types\n\n0 " << 8 * s << " xlo xhi\n0 " << 8 * s << " ylo yhi\n0 0.01 zlo zhi\n\nAtoms # sphere\n\n";
  int id = 0;
  for (int layer = 0; layer < 2; ++layer)
    for (int i = 0; i < 8; ++i)
      for (int j = 0; j < 8; ++j) {
        ++id;
        double x = std::fmod((i + 0.5 + 0.5 * layer) * s, 8 * s), y = std::fmod((j + 0.5 + 0.5 * layer) * s, 8 * s);
        const double z = R + 1e-7 + layer * (h + 2e-7);
        double dia = d;
        if (bad == "overlap" && id == 2) x += 0.3e-3;
        if (bad == "nonfinite" && id == 70) dia = 1e-120;
        o << id << " 1 " << dia << " 2500 " << x << " " << y << " " << z << "\n";
      }
  write(f, o.str());
}
// Whether the projectile (the last grain) overlaps a grain of the bed in a restart file.
bool projectile_touches(const fs::path& file) {
  dem::restart::Reader r(file, file.string());
  std::vector<dem::Vec3> x;
  std::vector<double> R;
  std::vector<std::uint32_t> id;
  r("particles/x", x);
  r("particles/R", R);
  r("particles/id", id);
  std::size_t p = id.size();
  for (std::size_t k = 0; k < id.size(); ++k)
    if (id[k] == id.size() - 1) p = k;
  BOOST_TEST_REQUIRE(p < id.size());
  for (std::size_t k = 0; k < id.size(); ++k)
    if (k != p && (x[k] - x[p]).norm() < R[k] + R[p]) return true;
  return false;
}
const std::vector<std::string> impact_args{"--bed", "bed.data", "--diameter", "1.5e-3", "--drop-height", "0.01", "--relax", "1e-3",
                                           "--max-time", "0.004", "--vtk-every", "100", "--quiet"};
}  // namespace

// The relax lasts 500 steps (dt = t_c/50), the projectile, dropped a skin above the bed at
// 0.44 m/s, touches it about 110 steps later and bounces off by step ~800. Checkpoints in the
// relax, at its last step, at the first step after it (the projectile just in), and with the
// projectile pressing into the bed.
BOOST_AUTO_TEST_CASE(impact_restart_is_bitwise) {
  TempDir t("impact");
  write_small_bed(t.path / "bed.data");
  for (long stop : {210L, 500L, 501L, 650L}) restart_matches("impact-walton", impact_args, stop, t.path, "impact" + std::to_string(stop));
  BOOST_TEST(!projectile_touches(t.path / "impact501_part/checkpoint.h5"));
  BOOST_TEST(projectile_touches(t.path / "impact650_part/checkpoint.h5"), "the checkpoint at step 650 should fall mid-impact");
  // The frames of a restarted run continue the collection: one per 100 steps, none twice.
  const std::string pvd = slurp(t.path / "impact650_part/vtk/particles.pvd");
  int frames = 0;
  for (std::size_t at = pvd.find("<DataSet"); at != std::string::npos; at = pvd.find("<DataSet", at + 1)) ++frames;
  BOOST_TEST(frames == 26);  // steps 0, 100, ..., 2500
  // Model and scene mismatches, and a change of the physics, are refused, nothing touched.
  const fs::path ck = "impact650_part/checkpoint.h5", keep = t.path / "impact650_part";
  // (Another model's file: this one stamped as impact-pournin's, which keeps the sanitized
  // build, .ci/run, to one impact binary.)
  put_bytes(t.path / "other_model.h5", bytes_of(t.path / ck));
  dem::restart::stamp(t.path / "other_model.h5", "impact-pournin", "impact");
  expect_refusal("impact-walton", {"--restart", "other_model.h5"}, t.path, "was written by impact-pournin, another model: allowed a file of impact-walton", keep);
  expect_refusal("bead_on_plane-pournin", {"--restart", ck.string()}, t.path, "was written by the scene impact (impact-walton)", keep);
  expect_refusal("deposition-walton", {"--restart", ck.string()}, t.path, "was written by the scene impact", keep);
  BOOST_TEST_REQUIRE(run("bead_on_plane-pournin", {"--out", "bead", "--max-steps", "10"}, t.path).status == 4);
  expect_refusal("impact-walton", {"--restart", "bead/checkpoint.h5"}, t.path, "was written by the scene bead_on_plane (bead_on_plane-pournin)", keep);
  expect_refusal("impact-walton", {"--restart", ck.string(), "--drop-height", "0.02"}, t.path,
                 "--drop-height = 0.02 differs from the restart file's: allowed 0.01", keep);
  // A limit the file has already reached (it used to take one step more and save that).
  expect_refusal("impact-walton", {"--restart", ck.string(), "--max-steps", "650"}, t.path,
                 "--max-steps = 650 is out of range: allowed more than the 650 steps the restart file has run", keep);
}

// A checkpoint outlives the arrival of a new option (the impact's --aim-x, 25 December): an
// option its file does not name passes at its default, which is what the build that wrote it
// did; set to anything, or any named option changed, it is refused with the option's name.
BOOST_AUTO_TEST_CASE(restart_accepts_options_newer_than_its_file_at_their_default) {
  const std::string file = "drop-height = 0.01\ne-n = 0.9\nmax-steps = 100\n";
  const std::string now = "drop-height = 0.01\ne-n = 0.9\naim-x = 0\nmax-steps = 200\n";
  auto message = [&](const std::string& now_text, bool aim_defaulted) -> std::string {
    try {
      dem::cli::restart_mismatch(file, now_text, [&](const std::string& k) { return k == "aim-x" && aim_defaulted; });
    } catch (const dem::ParameterError& e) {
      return e.what();
    }
    return "";
  };
  BOOST_CHECK_EQUAL(message(now, true), "");  // max-steps is run control: it may change
  BOOST_CHECK_EQUAL(message(now, false), "--aim-x = 0 differs from the restart file's: allowed (not set) "
                                         "(a restart continues the same run; only run-control options may change)");
  BOOST_CHECK(message("drop-height = 0.02\ne-n = 0.9\naim-x = 0\n", true).starts_with("--drop-height = 0.02 differs"));
}

// The relax (the bed alone, before the projectile) is watched like the rest of the run: grains
// through each other, or a non-finite state (checked every 64 steps), stop it with the
// diagnosis, a last frame and the state (cases/impact). Before, neither was seen until the
// relax was over, without frame or state.
BOOST_AUTO_TEST_CASE(impact_failure_during_the_relax_is_diagnosed) {
  TempDir t("impact_failure");
  const fs::path& d = t.path;
  for (const std::string bad : {"overlap", "nonfinite"}) {
    write_small_bed(d / (bad + ".data"), bad);
    std::vector<std::string> a = impact_args;
    a[1] = bad + ".data";
    a.insert(a.end(), {"--out", bad});
    const Outcome r = run("impact-walton", a, d);
    BOOST_TEST_CONTEXT(bad) {
      BOOST_TEST(r.status == 3, r.err);
      BOOST_TEST(r.err_lines() == 1);
      // the moved grain overlaps grain 64 by 0.24 R and grain 9 by 0.54 R: both beyond the 20 %
      // stop, the first contact in slot order is named
      const std::string want = bad == "overlap" ? "error: at step 1, t = 0 s grain 1 and grain 64 overlap by"
                                                : "error: the simulation became non-finite at step 64, t = 0.000128 s: position of grain 69";
      BOOST_TEST(r.err.find(want) != std::string::npos, r.err);
      BOOST_TEST(r.err.find("state in " + bad + "/failure.h5") != std::string::npos, r.err);
      BOOST_TEST(fs::exists(d / bad / "failure.h5"));
      BOOST_TEST(fs::exists(d / bad / "vtk/particles.pvd"));
      BOOST_TEST(!fs::exists(d / bad / "summary.json"));
      BOOST_TEST(slurp(d / bad / "provenance.json").find("\"status\": \"failed\"") != std::string::npos);
    }
  }
}

// The benchmark writes the provenance files and stops at its limits like every case (its timed
// loop looks at them between chunks of 64 steps), but keeps no checkpoints and writes over its
// own folder (cases/benchmark/run repeats into one).
BOOST_AUTO_TEST_CASE(benchmark_provenance_and_limits) {
  TempDir t("benchmark");
  const fs::path& d = t.path;
  write_small_bed(d / "bed.data");
  const std::vector<std::string> a{"--bed", "bed.data", "--warmup", "100", "--steps", "1000", "--quiet", "--out", "b"};
  const Outcome r = run("benchmark-walton", a, d);
  BOOST_TEST_REQUIRE(r.status == 0, r.err);
  const std::string prov = slurp(d / "b/provenance.json");
  for (const char* k : {"\"program\": \"benchmark-walton\"", "\"git_commit\"", "\"command_line\"", "\"status\": \"complete\"",
                        "\"final_step\": 1100"})
    BOOST_TEST(prov.find(k) != std::string::npos, "provenance lacks " << k);
  BOOST_TEST(slurp(d / "b/config.ini").find("steps = 1000\n") != std::string::npos);
  BOOST_TEST(run("benchmark-walton", a, d).status == 0);  // a repeat into the same folder
  for (long stop : {50L, 600L, 1099L}) {  // in the warm-up, and in the timed loop off the 64-step chunks
    std::vector<std::string> l = a;
    const std::string out = "l" + std::to_string(stop);
    l.back() = out;
    l.insert(l.end(), {"--max-steps", std::to_string(stop)});
    const Outcome s = run("benchmark-walton", l, d);
    BOOST_TEST_CONTEXT(stop) {
      BOOST_TEST(s.status == 4, s.err);
      BOOST_TEST(s.err.find("--max-steps = " + std::to_string(stop) + " reached") != std::string::npos, s.err);
      BOOST_TEST(slurp(d / out / "provenance.json").find("\"stopped_at_step\": " + std::to_string(stop)) != std::string::npos);
      BOOST_TEST(!fs::exists(d / out / "summary.json"));
      BOOST_TEST(!fs::exists(d / out / "checkpoint.h5"));
    }
  }
  std::vector<std::string> w = a;
  w[5] = "100000000";
  w.back() = "w";
  w.insert(w.end(), {"--max-wall-seconds", "0.5"});
  const Outcome s = run("benchmark-walton", w, d);
  BOOST_TEST(s.status == 4, s.err);
  BOOST_TEST(s.err.find("--max-wall-seconds = 0.5 reached") != std::string::npos, s.err);
  BOOST_TEST(s.seconds < 30);
  expect_refusal("benchmark-walton", {"--bed", "bed.data", "--out", "b", "--checkpoint-every", "5"}, d,
                 "--checkpoint-every = 5 is out of range: allowed 0 (benchmark-walton does not support restarts)", d / "b");
  expect_refusal("benchmark-walton", {"--bed", "bed.data", "--out", "b", "--steps", "0"}, d, "--steps = 0 is out of range", d / "b");
}

// 3D, frictional, dense, periodic sideways, grains re-sorted in memory every 20 builds.
const std::vector<std::string> deposition_args{"--grains", "150", "--width", "0.006", "--max-time", "0.08",
                                               "--vtk-every", "1000", "--quiet"};

BOOST_AUTO_TEST_CASE(deposition_restart_is_bitwise) {
  TempDir t("deposition");
  restart_matches("deposition-walton", deposition_args, 31234, t.path, "dep");
}

BOOST_AUTO_TEST_CASE(signals_checkpoint_and_resume) {
  TempDir t("signals");
  const fs::path& d = t.path;
  std::vector<std::string> full = deposition_args;
  full.insert(full.end(), {"--out", "full"});
  BOOST_TEST_REQUIRE(run("deposition-walton", full, d).status == 0);
  for (int sig : {SIGINT, SIGTERM}) {
    const std::string out = sig == SIGINT ? "int" : "term";
    std::vector<std::string> a = deposition_args;
    a.insert(a.end(), {"--out", out});
    const auto t0 = std::chrono::steady_clock::now();
    // Once the run has started (its provenance is written), wait a little and signal it.
    const Outcome r = run("deposition-walton", a, d, 60, [&](pid_t pid) {
      if (!fs::exists(d / out / "provenance.json")) return false;
      if (std::chrono::steady_clock::now() - t0 < std::chrono::milliseconds(300)) return false;
      kill(pid, sig);
      return true;
    });
    BOOST_TEST_CONTEXT(out) {
      BOOST_TEST_REQUIRE(r.status == 128 + sig, r.err);
      BOOST_TEST(r.err.find(sig == SIGINT ? "SIGINT received" : "SIGTERM received") != std::string::npos, r.err);
      BOOST_TEST(r.err.find("resume with --restart") != std::string::npos);
      BOOST_TEST(fs::exists(d / out / "checkpoint.h5"));
      BOOST_TEST(fs::exists(d / out / "vtk/particles.pvd"));  // the last frame
      BOOST_TEST(!fs::exists(d / out / "summary.json"));
      const Outcome resumed = run("deposition-walton", {"--restart", out + "/checkpoint.h5", "--quiet"}, d);
      BOOST_TEST_REQUIRE(resumed.status == 0, resumed.err);
      expect_same_output(d / "full", d / out);
    }
  }
}

// What another run holding a folder looks like to a run: the lock lock_out takes.
struct HeldFolder {
  int fd;
  explicit HeldFolder(const fs::path& dir) : fd(open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC)) {
    BOOST_TEST_REQUIRE(fd >= 0);
    BOOST_TEST_REQUIRE(flock(fd, LOCK_EX | LOCK_NB) == 0);
  }
  ~HeldFolder() { close(fd); }
};

// Two runs writing one folder wrote the same checkpoint temporary and renamed each other's files
// away (runs died on a create or a rename). A second run is refused, fresh (even with
// --overwrite, which would delete the first run's files) or restarting, and touches nothing;
// once the folder is free, the same restart runs.
BOOST_AUTO_TEST_CASE(one_run_at_a_time_in_an_output_folder) {
  TempDir t("busy");
  const fs::path& d = t.path;
  BOOST_TEST_REQUIRE(run("column-pournin", {"--out", "part", "--max-steps", "700"}, d).status == 4);
  {
    HeldFolder held(d / "part");
    expect_refusal("column-pournin", {"--out", "part", "--overwrite"}, d,
                   "--out = part is in use by another run: allowed a folder no other run is writing into", d / "part");
    expect_refusal("column-pournin", {"--restart", "part/checkpoint.h5", "--max-steps", "100000"}, d,
                   "--restart = part/checkpoint.h5: its output folder part is in use by another run", d / "part");
  }
  // A live run: a second deposition into its folder while it runs, then the first is stopped.
  fs::create_directories(d / "second");
  std::vector<std::string> a = deposition_args;
  a.insert(a.end(), {"--out", "live"});
  Outcome second;
  const Outcome first = run("deposition-walton", a, d, 60, [&](pid_t pid) {
    if (!fs::exists(d / "live" / "provenance.json")) return false;
    std::vector<std::string> b = deposition_args;
    b.insert(b.end(), {"--out", "../live", "--overwrite"});
    second = run("deposition-walton", b, d / "second");
    kill(pid, SIGTERM);
    return true;
  });
  BOOST_TEST(second.status == 2, second.err);
  BOOST_TEST(second.err_lines() == 1);
  BOOST_TEST(second.err.find("--out = ../live is in use by another run") != std::string::npos, second.err);
  BOOST_TEST(fs::exists(d / "live" / "provenance.json"));  // the refusal removed nothing of the first run's
  BOOST_TEST(first.status == 128 + SIGTERM, first.err);
  BOOST_TEST(fs::exists(d / "live" / "checkpoint.h5"));
  // Free again: the restart runs.
  BOOST_TEST(run("column-pournin", {"--restart", "part/checkpoint.h5", "--max-steps", "100000"}, d).status == 0);
}

BOOST_AUTO_TEST_CASE(restart_file_refusals) {
  TempDir t("files");
  const fs::path& d = t.path;
  BOOST_TEST_REQUIRE(run("column-pournin", {"--out", "part", "--max-steps", "700"}, d).status == 4);
  BOOST_TEST_REQUIRE(run("column-walton", {"--out", "walton", "--max-steps", "700"}, d).status == 4);
  BOOST_TEST_REQUIRE(run("collision-pournin", {"--out", "coll", "--max-steps", "100"}, d).status == 4);
  const fs::path ck = d / "part/checkpoint.h5", keep = d / "part";
  const std::string good = bytes_of(ck);
  auto variant = [&](const std::string& name, const std::string& bytes) { put_bytes(d / name, bytes); return name; };
  auto restart = [&](const std::string& file) { return std::vector<std::string>{"--restart", file}; };
  expect_refusal("column-pournin", restart(variant("half.h5", good.substr(0, good.size() / 2))), d, "is truncated or extended", keep);
  expect_refusal("column-pournin", restart(variant("short.h5", good.substr(0, 100))), d, "is truncated (100 bytes", keep);
  expect_refusal("column-pournin", restart(variant("long.h5", good + "x")), d, "is truncated or extended", keep);
  std::string flip = good;
  flip[good.size() / 2] ^= 0x10;
  expect_refusal("column-pournin", restart(variant("flip.h5", flip)), d, "is corrupted (payload checksum mismatch)", keep);
  std::string head = good;
  head[50] ^= 0x01;
  expect_refusal("column-pournin", restart(variant("head.h5", head)), d, "is corrupted (header checksum mismatch)", keep);
  variant("v2.h5", good);
  set_version(d / "v2.h5", 2);
  expect_refusal("column-pournin", restart("v2.h5"), d, "has format version 2: allowed version 1", keep);
  expect_refusal("column-pournin", restart("walton/checkpoint.h5"), d, "was written by column-walton, another model: allowed a file of column-pournin", keep);
  expect_refusal("column-pournin", restart("coll/checkpoint.h5"), d, "was written by the scene collision", keep);
  expect_refusal("column-pournin", restart(variant("text.h5", std::string(2000, 'x'))), d, "is not a restart file", keep);
  expect_refusal("column-pournin", restart("nothing.h5"), d, "cannot be read", keep);
  expect_refusal("column-pournin", {"--restart", "part/checkpoint.h5", "--e-n", "0.8"}, d,
                 "--e-n = 0.80000000000000004 differs from the restart file's: allowed 0.90000000000000002", keep);
  // Right checksum, wrong content: caught before any loop indexes with it (a limit beyond the
  // file's 700 steps, which would be refused first).
  auto resume = [&](const std::string& file) { return std::vector<std::string>{"--restart", file, "--max-steps", "100000"}; };
  variant("partner.h5", good);
  poke<std::uint32_t>(d / "partner.h5", "pairs/other", 0, 12345u, H5T_NATIVE_UINT32);
  expect_refusal("column-pournin", resume("partner.h5"), d, "inconsistent state: contact partners", keep);
  variant("ids.h5", good);
  poke<std::uint32_t>(d / "ids.h5", "particles/id", 3, 2u, H5T_NATIVE_UINT32);
  expect_refusal("column-pournin", resume("ids.h5"), d, "inconsistent state: grain ids", keep);
  // A checkpoint written at the very step a run ended: that run is complete.
  BOOST_TEST_REQUIRE(run("collision-walton", {"--out", "done", "--checkpoint-every", "1"}, d).status == 0);
  expect_refusal("collision-walton", restart("done/checkpoint.h5"), d, "where the run ended", d / "done");
  // The untouched file still resumes.
  BOOST_TEST(run("column-pournin", {"--restart", "part/checkpoint.h5", "--max-steps", "100000"}, d).status == 0);
}

BOOST_AUTO_TEST_CASE(failure_is_diagnosed_with_a_last_frame_and_state) {
  TempDir t("failure");
  const fs::path& d = t.path;
  const Outcome r = run("collision-walton", {"--speed", "1000", "--vtk-every", "50", "--out", "f"}, d);
  BOOST_TEST(r.status == 3, r.err);
  BOOST_TEST(r.err_lines() == 1);
  for (const char* k : {"error: at step ", "grain 0 and grain 1", "model walton branch ", "go through each other", "f/failure.h5"})
    BOOST_TEST(r.err.find(k) != std::string::npos, "diagnosis lacks '" << k << "': " << r.err);
  BOOST_TEST(fs::exists(d / "f/failure.h5"));
  BOOST_TEST(fs::exists(d / "f/vtk/particles.pvd"));
  BOOST_TEST(!fs::exists(d / "f/summary.json"));
  BOOST_TEST(slurp(d / "f/provenance.json").find("\"status\": \"failed\"") != std::string::npos);
  expect_refusal("collision-walton", {"--restart", "f/failure.h5"}, d, "holds the state at a failure", d / "f");
}

// A non-finite grain is named, with its contact and the model's branch.
BOOST_AUTO_TEST_CASE(nonfinite_diagnosis_names_the_grain) {
  dem::column::ColumnSimulator<dem::Pournin> sim(dem::Pournin::Params::calibrate({0.9, 0.9, 1e-4, 0.5, 0.5}, false), 5e-7);
  sim.walls.push_back(dem::Wall{});
  for (int k = 0; k < 4; ++k) sim.particles.add(dem::Vec3(0, 0, 0.018 + k * 0.036), 0.018, 0.188, dem::Vec3(0, 0, -0.2));
  for (int k = 0; k < 100; ++k) sim.step();
  int called = 0;
  sim.on_failure = [&] { ++called; };
  sim.particles.v[0].z() = std::numeric_limits<double>::quiet_NaN();
  try {
    sim.require_finite();
    BOOST_FAIL("no failure");
  } catch (const dem::RunFailure& e) {
    const std::string m = e.what();
    BOOST_TEST(m.find("step 100") != std::string::npos, m);
    BOOST_TEST(m.find("velocity of grain 0; contact with ") != std::string::npos, m);
    BOOST_TEST(m.find(", model pournin branch ") != std::string::npos, m);
  }
  BOOST_TEST(called == 1);
}

// In process: a state saved by visit_state and loaded into a freshly set-up simulator continues
// bit for bit; and leaving out any one of the members that matter is noticed (a different
// continuation or a refusal): the comparison is sensitive.
namespace {
using ColumnSim = dem::column::ColumnSimulator<dem::Pournin>;
ColumnSim fresh_column() {
  ColumnSim sim(dem::Pournin::Params::calibrate({0.9, 0.9, 1e-4, 0.5, 0.5}, false), 5e-7);
  sim.walls.push_back(dem::Wall{});
  for (int k = 0; k < 6; ++k) sim.particles.add(dem::Vec3(0, 0, 0.018 + k * 0.036), 0.018, 0.188, dem::Vec3(0, 0, -0.2));
  return sim;
}
// Loads everything but one member (which keeps the fresh simulator's value).
struct Forgetful : dem::restart::Reader {
  std::string skip;
  Forgetful(const fs::path& f, std::string s) : Reader(f, f.string()), skip(std::move(s)) {}
  template <class T>
  void operator()(const std::string& name, T& x) {
    if (name != skip) Reader::operator()(name, x);
  }
};
std::vector<double> fingerprint(const ColumnSim& s) {
  std::vector<double> v;
  for (std::size_t k = 0; k < s.particles.size(); ++k)
    for (int a = 0; a < 3; ++a) v.insert(v.end(), {s.particles.x[k][a], s.particles.v[k][a]});
  v.push_back(s.contact_work());
  v.push_back(s.time);
  return v;
}
}  // namespace

BOOST_AUTO_TEST_CASE(visit_state_round_trip_and_every_member_matters) {
  TempDir t("visit");
  const fs::path file = t.path / "state.h5";
  ColumnSim a = fresh_column();
  for (int k = 0; k < 300; ++k) a.step();  // mid-contact: the plate and the first beads overlap
  BOOST_TEST_REQUIRE(a.wall_contact_count() + a.pair_contact_count() > 0u);
  {
    dem::restart::Writer w(file);
    a.visit_state(w);
    w.close();
  }
  dem::restart::stamp(file, "column-pournin", "column");
  BOOST_TEST(dem::restart::check_file(file, "state").program == "column-pournin");
  for (int k = 0; k < 500; ++k) a.step();
  const auto reference = fingerprint(a);
  {
    ColumnSim b = fresh_column();
    dem::restart::Reader r(file, "state");
    b.visit_state(r);
    for (int k = 0; k < 500; ++k) b.step();
    BOOST_TEST((fingerprint(b) == reference), "the restarted simulator diverged");
  }
  int noticed = 0;
  const std::vector<std::string> members{"particles/x", "particles/v", "particles/f", "pairs/records", "pairs/on",
                                         "wall_contacts/records", "wall_contacts/on", "sim/time", "pairs/row"};
  for (const std::string& m : members) {
    ColumnSim b = fresh_column();
    try {
      Forgetful r(file, m);
      b.visit_state(r);
      for (int k = 0; k < 500; ++k) b.step();
      if (fingerprint(b) != reference) ++noticed;
      else BOOST_TEST_MESSAGE("leaving out " << m << " went unnoticed");
    } catch (const std::exception& e) {
      ++noticed;  // refused as inconsistent
    }
  }
  BOOST_TEST(noticed == static_cast<int>(members.size()));
}
