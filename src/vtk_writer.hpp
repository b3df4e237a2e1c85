// VTK XML output without VTK in the header: the simulator fills a plain Mesh, and
// vtk_writer.cpp (compiled once) turns it into a .vtu with VTK's own XML writer. One
// VtkSeries per stream (particles, contacts, walls), each with its .pvd collection.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "../models/common.hpp"

namespace dem::vtk {

struct Field {
  std::string name;
  int components = 1;
  bool integer = false;
  std::vector<double> values;  // components values per point or cell, interleaved
};

enum class CellKind { vertex, line, polygon };

struct Mesh {
  std::vector<Vec3> points;
  CellKind kind = CellKind::vertex;
  std::vector<std::vector<std::int64_t>> cells;  // point indices; vertices: one per point
  std::vector<Field> point_data, cell_data;
  std::vector<std::pair<std::string, std::string>> field_data;  // e.g. a legend
};

struct Options {
  bool ascii = false;    // for debugging; default appended binary
  bool compress = true;  // zlib
};

// Frames dir/<name>_<k>.vtu and the collection dir/<name>.pvd. Every file is written to a
// temporary and renamed, and the .pvd is rewritten after each frame: a run stopped at any
// moment leaves a collection that lists exactly the complete frames.
class Series {
 public:
  Series(std::filesystem::path dir, std::string name, Options opt);
  void write(double time, const Mesh& mesh);
  const std::vector<std::pair<double, std::string>>& frames() const { return frames_; }
  // A restarted run (issue 10): the collection continues from these frames, later ones dropped.
  void resume(std::vector<std::pair<double, std::string>> frames);

 private:
  void write_pvd() const;
  std::filesystem::path dir_;
  std::string name_;
  Options opt_;
  std::vector<std::pair<double, std::string>> frames_;
};

// Read back a .vtu (tests, tools): the same plain Mesh.
Mesh read_vtu(const std::filesystem::path& file);
// The (time, file) list of a .pvd; throws if it does not parse.
std::vector<std::pair<double, std::string>> read_pvd(const std::filesystem::path& file);

}  // namespace dem::vtk
