#include "vtk_writer.hpp"

#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkDoubleArray.h>
#include <vtkFieldData.h>
#include <vtkIntArray.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkSMPTools.h>
#include <vtkSmartPointer.h>
#include <vtkStringArray.h>
#include <vtkUnstructuredGrid.h>
#include <vtkXMLDataElement.h>
#include <vtkXMLUnstructuredGridReader.h>
#include <vtkXMLUnstructuredGridWriter.h>
#include <vtkXMLUtilities.h>

#include <cstdio>
#ifdef __GLIBC__
#include <malloc.h>
#endif
#include <fstream>
#include <iomanip>
#include <sstream>
#include <stdexcept>

namespace dem::vtk {

namespace {

vtkSmartPointer<vtkDataArray> make_array(const Field& f, std::size_t count) {
  vtkSmartPointer<vtkDataArray> a;
  if (f.integer) a = vtkSmartPointer<vtkIntArray>::New();
  else a = vtkSmartPointer<vtkDoubleArray>::New();
  a->SetName(f.name.c_str());
  a->SetNumberOfComponents(f.components);
  a->SetNumberOfTuples(static_cast<vtkIdType>(count));
  if (f.values.size() != count * f.components)
    throw std::logic_error("vtk field " + f.name + " has the wrong size");
  for (std::size_t k = 0; k < f.values.size(); ++k)
    a->SetComponent(static_cast<vtkIdType>(k / f.components), static_cast<int>(k % f.components), f.values[k]);
  return a;
}

}  // namespace

Series::Series(std::filesystem::path dir, std::string name, Options opt)
    : dir_(std::move(dir)), name_(std::move(name)), opt_(opt) {
  std::filesystem::create_directories(dir_);
  // Frames are small: VTK's threaded loops (its std::thread backend) only add start-up cost
  // here, and the simulator owns the cores.
  vtkSMPTools::SetBackend("Sequential");
#ifdef __GLIBC__
  // Each frame allocates and frees a few hundred kB (zlib state, VTK buffers). By default glibc
  // hands that memory back to the kernel every time and faults it in again on the next frame,
  // which cost ten times the writing itself; keep it instead.
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
  mallopt(M_MMAP_THRESHOLD, 64 << 20);
#endif
}

void Series::write(double time, const Mesh& m) {
  vtkNew<vtkUnstructuredGrid> grid;
  vtkNew<vtkPoints> pts;
  pts->SetDataTypeToDouble();
  pts->SetNumberOfPoints(static_cast<vtkIdType>(m.points.size()));
  for (std::size_t k = 0; k < m.points.size(); ++k)
    pts->SetPoint(static_cast<vtkIdType>(k), m.points[k].x(), m.points[k].y(), m.points[k].z());
  grid->SetPoints(pts);
  const int type = m.kind == CellKind::vertex ? VTK_VERTEX : m.kind == CellKind::line ? VTK_LINE : VTK_POLYGON;
  grid->Allocate(static_cast<vtkIdType>(m.cells.size()));
  for (const auto& c : m.cells) {
    std::vector<vtkIdType> ids(c.begin(), c.end());
    grid->InsertNextCell(type, static_cast<vtkIdType>(ids.size()), ids.data());
  }
  for (const Field& f : m.point_data) grid->GetPointData()->AddArray(make_array(f, m.points.size()));
  for (const Field& f : m.cell_data) grid->GetCellData()->AddArray(make_array(f, m.cells.size()));
  for (const auto& [key, text] : m.field_data) {
    vtkNew<vtkStringArray> s;
    s->SetName(key.c_str());
    s->InsertNextValue(text);
    grid->GetFieldData()->AddArray(s);
  }

  std::ostringstream file;
  file << name_ << "_" << std::setw(6) << std::setfill('0') << frames_.size() << ".vtu";
  const auto path = dir_ / file.str(), tmp = dir_ / (file.str() + ".tmp");
  vtkNew<vtkXMLUnstructuredGridWriter> w;
  w->SetInputData(grid);
  // Into memory first: VTK's file writer seeks back and forth in small writes (hundreds of
  // system calls per frame); one write of the finished string is many times faster.
  w->WriteToOutputStringOn();
  if (opt_.ascii) w->SetDataModeToAscii();
  else { w->SetDataModeToAppended(); w->EncodeAppendedDataOff(); }
  if (opt_.compress && !opt_.ascii) {
    w->SetCompressorTypeToZLib();
    w->SetCompressionLevel(1);  // fast: frames are small and many
  } else {
    w->SetCompressorTypeToNone();
  }
  if (w->Write() != 1) throw std::runtime_error("cannot encode frame " + file.str());
  {
    std::ofstream o(tmp, std::ios::binary);
    const std::string& bytes = w->GetOutputString();
    o.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (!o) throw std::runtime_error("cannot write " + tmp.string());
  }
  std::filesystem::rename(tmp, path);
  frames_.emplace_back(time, file.str());
  write_pvd();
}

// Restarts (issue 10): continue the collection from these frames; later ones are dropped.
void Series::resume(std::vector<std::pair<double, std::string>> frames) {
  frames_ = std::move(frames);
  write_pvd();
}

void Series::write_pvd() const {
  std::ostringstream pvd;
  pvd << "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
      << "  <Collection>\n";
  pvd.precision(17);
  for (const auto& [t, f] : frames_)
    pvd << "    <DataSet timestep=\"" << t << "\" group=\"\" part=\"0\" file=\"" << f << "\"/>\n";
  pvd << "  </Collection>\n</VTKFile>\n";
  const auto pvd_path = dir_ / (name_ + ".pvd"), pvd_tmp = dir_ / (name_ + ".pvd.tmp");
  {
    std::ofstream o(pvd_tmp);
    o << pvd.str();
    if (!o) throw std::runtime_error("cannot write " + pvd_tmp.string());
  }
  std::filesystem::rename(pvd_tmp, pvd_path);
}

Mesh read_vtu(const std::filesystem::path& file) {
  if (!std::filesystem::exists(file)) throw std::runtime_error("no such file " + file.string());
  vtkNew<vtkXMLUnstructuredGridReader> r;
  r->SetFileName(file.string().c_str());
  r->Update();
  vtkUnstructuredGrid* g = r->GetOutput();
  if (!g || r->GetErrorCode() != 0) throw std::runtime_error("cannot read " + file.string());
  Mesh m;
  for (vtkIdType k = 0; k < g->GetNumberOfPoints(); ++k) {
    double p[3];
    g->GetPoint(k, p);
    m.points.emplace_back(p[0], p[1], p[2]);
  }
  for (vtkIdType k = 0; k < g->GetNumberOfCells(); ++k) {
    vtkIdType n;
    const vtkIdType* ids;
    g->GetCellPoints(k, n, ids);
    m.cells.emplace_back(ids, ids + n);
    const int type = g->GetCellType(k);
    m.kind = type == VTK_VERTEX ? CellKind::vertex : type == VTK_LINE ? CellKind::line : CellKind::polygon;
  }
  auto fields = [](vtkDataSetAttributes* d, std::vector<Field>& out) {
    for (int a = 0; a < d->GetNumberOfArrays(); ++a) {
      vtkDataArray* arr = d->GetArray(a);
      Field f{arr->GetName(), arr->GetNumberOfComponents(), vtkIntArray::SafeDownCast(arr) != nullptr, {}};
      for (vtkIdType t = 0; t < arr->GetNumberOfTuples(); ++t)
        for (int c = 0; c < f.components; ++c) f.values.push_back(arr->GetComponent(t, c));
      out.push_back(f);
    }
  };
  fields(g->GetPointData(), m.point_data);
  fields(g->GetCellData(), m.cell_data);
  vtkFieldData* fd = g->GetFieldData();
  for (int a = 0; a < fd->GetNumberOfArrays(); ++a)
    if (auto* s = vtkStringArray::SafeDownCast(fd->GetAbstractArray(a)))
      m.field_data.emplace_back(s->GetName(), s->GetNumberOfValues() ? s->GetValue(0) : "");
  return m;
}

std::vector<std::pair<double, std::string>> read_pvd(const std::filesystem::path& file) {
  vtkSmartPointer<vtkXMLDataElement> root;
  root.TakeReference(vtkXMLUtilities::ReadElementFromFile(file.string().c_str()));
  if (!root || std::string(root->GetName()) != "VTKFile")
    throw std::runtime_error("not a VTK collection: " + file.string());
  vtkXMLDataElement* coll = root->FindNestedElementWithName("Collection");
  if (!coll) throw std::runtime_error("no Collection in " + file.string());
  std::vector<std::pair<double, std::string>> out;
  for (int k = 0; k < coll->GetNumberOfNestedElements(); ++k) {
    vtkXMLDataElement* d = coll->GetNestedElement(k);
    double t = 0;
    if (!d->GetScalarAttribute("timestep", t) || !d->GetAttribute("file"))
      throw std::runtime_error("malformed DataSet in " + file.string());
    out.emplace_back(t, d->GetAttribute("file"));
  }
  return out;
}

}  // namespace dem::vtk
