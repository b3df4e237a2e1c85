// Restart files (issue 10): the whole state a run needs to continue bit for bit, in HDF5.
//
// Layout. An HDF5 file (h5py, h5dump and ParaView open it) behind a 512-byte user block that
// HDF5 itself skips. The user block is our header, checked before HDF5 reads a byte:
//   0   16 bytes  magic "GDEM-RESTART\n\0\0\0"
//   16  u32       format version (restart_format_version)
//   20  u32       header size (512)
//   24  u64       payload bytes (the HDF5 part: file size - 512)
//   32  u64       CRC-64/XZ of the payload
//   40  char[64]  program, e.g. "column-pournin" (NUL padded)
//   104 char[64]  scene (the case's name and variant, e.g. "column")
//   504 u64       CRC-64/XZ of bytes 0 .. 503
// A file that is truncated, corrupted, of another version or written by another program is
// refused on this header alone, so a damaged file never reaches the HDF5 parser (which is not
// hardened against hostile input). Inside: root attributes (strings) format, program, model,
// scene, config (the resolved configuration, a config file), git_commit, written (UTC); one
// dataset per member of Simulator::visit_state (grain arrays N x 3 or N; contact tables as
// CSR rows; contact records and small structs as N x sizeof bytes, their layout that of the
// model's plain-data states), /case/* (the case's own running state), /vtk/* (the ParaView
// collections so far).
#pragma once

#include <hdf5.h>

#include <array>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "../models/common.hpp"

namespace dem::restart {

inline constexpr std::uint32_t format_version = 1;
inline constexpr std::size_t header_size = 512;
inline constexpr char magic[16] = "GDEM-RESTART\n\0\0";

// A file we refuse: one line saying why.
struct Error : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

// CRC-64/XZ (ECMA-182 polynomial, reflected), as xz and 7-zip use it.
class Crc64 {
 public:
  void add(const void* data, std::size_t n) {
    static const std::array<std::uint64_t, 256> table = [] {
      std::array<std::uint64_t, 256> t{};
      for (std::uint64_t i = 0; i < 256; ++i) {
        std::uint64_t c = i;
        for (int k = 0; k < 8; ++k) c = (c & 1) ? (c >> 1) ^ 0xC96C5795D7870F42ull : c >> 1;
        t[i] = c;
      }
      return t;
    }();
    const auto* b = static_cast<const unsigned char*>(data);
    for (std::size_t k = 0; k < n; ++k) crc_ = table[(crc_ ^ b[k]) & 0xff] ^ (crc_ >> 8);
  }
  std::uint64_t value() const { return ~crc_; }

 private:
  std::uint64_t crc_ = ~0ull;
};

struct Header {
  std::uint32_t version = 0;
  std::uint64_t payload = 0, crc = 0;
  std::string program, scene;
};

namespace detail {
inline void put_string(unsigned char* at, const std::string& s) {
  std::memcpy(at, s.data(), std::min<std::size_t>(s.size(), 63));
}
inline std::string get_string(const unsigned char* at) {
  std::size_t n = 0;
  while (n < 63 && at[n] != 0) ++n;
  std::string s(reinterpret_cast<const char*>(at), n);
  for (char& c : s) if (static_cast<unsigned char>(c) < 32 || static_cast<unsigned char>(c) > 126) c = '?';
  return s;
}
inline std::uint64_t crc_of_file(std::FILE* f, std::uint64_t from, std::uint64_t bytes) {
  Crc64 c;
  std::vector<unsigned char> buf(1 << 20);
  if (std::fseek(f, static_cast<long>(from), SEEK_SET) != 0) return 0;
  while (bytes > 0) {
    const std::size_t want = static_cast<std::size_t>(std::min<std::uint64_t>(bytes, buf.size()));
    const std::size_t got = std::fread(buf.data(), 1, want, f);
    if (got == 0) break;
    c.add(buf.data(), got);
    bytes -= got;
  }
  return c.value();
}
}  // namespace detail

// Read and check the header and the payload's checksum. `what` names the file in messages.
inline Header check_file(const std::filesystem::path& file, const std::string& what) {
  std::error_code ec;
  const auto size = std::filesystem::file_size(file, ec);
  if (ec) throw Error(what + " cannot be read: allowed an existing restart file");
  if (size < header_size)
    throw Error(what + " is truncated (" + std::to_string(size) + " bytes, less than the 512-byte header): allowed a complete restart file");
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(file.c_str(), "rb"), &std::fclose);
  if (!f) throw Error(what + " cannot be read: allowed a readable restart file");
  unsigned char h[header_size];
  if (std::fread(h, 1, header_size, f.get()) != header_size) throw Error(what + " cannot be read");
  if (std::memcmp(h, magic, sizeof magic) != 0)
    throw Error(what + " is not a restart file (no GDEM-RESTART header): allowed a file written by --checkpoint-every");
  Crc64 hc;
  hc.add(h, 504);
  std::uint64_t stored_hc;
  std::memcpy(&stored_hc, h + 504, 8);
  if (hc.value() != stored_hc) throw Error(what + " is corrupted (header checksum mismatch): allowed an intact restart file");
  Header r;
  std::memcpy(&r.version, h + 16, 4);
  std::memcpy(&r.payload, h + 24, 8);
  std::memcpy(&r.crc, h + 32, 8);
  r.program = detail::get_string(h + 40);
  r.scene = detail::get_string(h + 104);
  if (r.version != format_version)
    throw Error(what + " has format version " + std::to_string(r.version) + ": allowed version " +
                std::to_string(format_version) + " (this build)");
  if (size - header_size != r.payload)
    throw Error(what + " is truncated or extended (" + std::to_string(size - header_size) + " payload bytes, header says " +
                std::to_string(r.payload) + "): allowed a complete restart file");
  if (detail::crc_of_file(f.get(), header_size, r.payload) != r.crc)
    throw Error(what + " is corrupted (payload checksum mismatch): allowed an intact restart file");
  return r;
}

// Stamp the header of a file HDF5 has just closed (its first 512 bytes are the user block).
inline void stamp(const std::filesystem::path& file, const std::string& program, const std::string& scene) {
  const auto size = std::filesystem::file_size(file);
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(file.c_str(), "r+b"), &std::fclose);
  if (!f) throw std::runtime_error("cannot write " + file.string());
  unsigned char h[header_size] = {};
  std::memcpy(h, magic, sizeof magic);
  const std::uint32_t v = format_version, hs = header_size;
  const std::uint64_t payload = size - header_size, crc = detail::crc_of_file(f.get(), header_size, payload);
  std::memcpy(h + 16, &v, 4);
  std::memcpy(h + 20, &hs, 4);
  std::memcpy(h + 24, &payload, 8);
  std::memcpy(h + 32, &crc, 8);
  detail::put_string(h + 40, program);
  detail::put_string(h + 104, scene);
  Crc64 hc;
  hc.add(h, 504);
  const std::uint64_t hcv = hc.value();
  std::memcpy(h + 504, &hcv, 8);
  if (std::fseek(f.get(), 0, SEEK_SET) != 0 || std::fwrite(h, 1, header_size, f.get()) != header_size ||
      std::fflush(f.get()) != 0)
    throw std::runtime_error("cannot write " + file.string());
}

// Types stored as numbers (readable as such from Python); everything else is stored as its
// bytes, N x sizeof(T): plain-data structs (contact records, walls, model parameters).
template <class T> struct h5_type;
template <> struct h5_type<double> { static hid_t get() { return H5T_NATIVE_DOUBLE; } };
template <> struct h5_type<std::uint32_t> { static hid_t get() { return H5T_NATIVE_UINT32; } };
template <> struct h5_type<std::uint8_t> { static hid_t get() { return H5T_NATIVE_UINT8; } };
template <> struct h5_type<long> { static hid_t get() { return H5T_NATIVE_LONG; } };
template <class T> concept numeric = requires { h5_type<T>::get(); };
template <class T> inline constexpr bool is_vector = false;
template <class T, class A> inline constexpr bool is_vector<std::vector<T, A>> = true;

class File {
 public:
  File() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }  // errors are ours to report
  ~File() { if (id_ >= 0) H5Fclose(id_); }
  File(const File&) = delete;
  File& operator=(const File&) = delete;
  hid_t id() const { return id_; }

 protected:
  hid_t id_ = -1;
};

class Writer : public File {
 public:
  static constexpr bool loading = false;
  explicit Writer(const std::filesystem::path& file) {
    const hid_t fcpl = H5Pcreate(H5P_FILE_CREATE);
    H5Pset_userblock(fcpl, header_size);
    id_ = H5Fcreate(file.c_str(), H5F_ACC_TRUNC, fcpl, H5P_DEFAULT);
    H5Pclose(fcpl);
    if (id_ < 0) throw std::runtime_error("cannot create " + file.string());
    lcpl_ = H5Pcreate(H5P_LINK_CREATE);
    H5Pset_create_intermediate_group(lcpl_, 1);
  }
  ~Writer() { H5Pclose(lcpl_); }
  void close() { if (H5Fclose(id_) < 0) throw std::runtime_error("cannot close a restart file"); id_ = -1; }

  void attribute(const std::string& name, const std::string& value) {
    const hid_t t = H5Tcopy(H5T_C_S1);
    H5Tset_size(t, std::max<std::size_t>(value.size(), 1));
    const hid_t s = H5Screate(H5S_SCALAR);
    const hid_t a = H5Acreate2(id_, name.c_str(), t, s, H5P_DEFAULT, H5P_DEFAULT);
    const herr_t e = a < 0 ? -1 : H5Awrite(a, t, value.empty() ? "" : value.data());
    if (a >= 0) H5Aclose(a);
    H5Sclose(s);
    H5Tclose(t);
    if (e < 0) throw std::runtime_error("cannot write attribute " + name);
  }

  template <class T>
  void operator()(const std::string& name, std::vector<T>& v) {
    if constexpr (std::is_same_v<T, Vec3>) write(name, H5T_NATIVE_DOUBLE, v.data(), v.size(), 3);
    else if constexpr (numeric<T>) write(name, h5_type<T>::get(), v.data(), v.size(), 0);
    else write(name, H5T_NATIVE_UINT8, v.data(), v.size(), sizeof(T));
  }
  template <class T>
    requires(!is_vector<T>)
  void operator()(const std::string& name, T& x) {
    if constexpr (std::is_same_v<T, bool>) { std::uint8_t b = x; write(name, H5T_NATIVE_UINT8, &b, 1, 0); }
    else if constexpr (std::is_same_v<T, Vec3>) write(name, H5T_NATIVE_DOUBLE, x.data(), 1, 3);
    else if constexpr (numeric<T>) write(name, h5_type<T>::get(), &x, 1, 0);
    else write(name, H5T_NATIVE_UINT8, &x, 1, sizeof(T));
  }
  void bytes(const std::string& name, const std::string& b) { write(name, H5T_NATIVE_UINT8, b.data(), b.size(), 0); }

 private:
  hid_t lcpl_ = -1;
  void write(const std::string& name, hid_t type, const void* data, std::size_t n, std::size_t cols) {
    hsize_t dims[2] = {n, cols};
    const hid_t s = H5Screate_simple(cols ? 2 : 1, dims, nullptr);
    const hid_t d = H5Dcreate2(id_, name.c_str(), type, s, lcpl_, H5P_DEFAULT, H5P_DEFAULT);
    herr_t e = d < 0 ? -1 : 0;
    if (d >= 0 && n > 0) e = H5Dwrite(d, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data);
    if (d >= 0) H5Dclose(d);
    H5Sclose(s);
    if (e < 0) throw std::runtime_error("cannot write dataset " + name + " of a restart file");
  }
};

class Reader : public File {
 public:
  static constexpr bool loading = true;
  Reader(const std::filesystem::path& file, std::string what) : what_(std::move(what)) {
    id_ = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    if (id_ < 0) throw Error(what_ + " is not a readable HDF5 file: allowed a restart file written by --checkpoint-every");
  }
  std::string attribute(const std::string& name) const {
    const hid_t a = H5Aopen(id_, name.c_str(), H5P_DEFAULT);
    if (a < 0) throw Error(what_ + " has no attribute '" + name + "': allowed a complete restart file");
    const hid_t t = H5Aget_type(a);
    const std::size_t n = H5Tget_size(t);
    std::string v(n, '\0');
    const hid_t mt = H5Tcopy(H5T_C_S1);
    H5Tset_size(mt, n);
    const herr_t e = H5Tget_class(t) == H5T_STRING ? H5Aread(a, mt, v.data()) : -1;
    H5Tclose(mt);
    H5Tclose(t);
    H5Aclose(a);
    if (e < 0) throw Error(what_ + ": attribute '" + name + "' is not a string");
    while (!v.empty() && v.back() == '\0') v.pop_back();
    return v;
  }
  bool has(const std::string& name) const { return H5Lexists(id_, name.c_str(), H5P_DEFAULT) > 0; }

  template <class T>
  void operator()(const std::string& name, std::vector<T>& v) {
    if constexpr (std::is_same_v<T, Vec3>) { v.resize(rows(name, H5T_NATIVE_DOUBLE, 3)); read(name, H5T_NATIVE_DOUBLE, v.data()); }
    else if constexpr (numeric<T>) { v.resize(rows(name, h5_type<T>::get(), 0)); read(name, h5_type<T>::get(), v.data()); }
    else { v.resize(rows(name, H5T_NATIVE_UINT8, sizeof(T))); read(name, H5T_NATIVE_UINT8, v.data()); }
  }
  template <class T>
    requires(!is_vector<T>)
  void operator()(const std::string& name, T& x) {
    auto one = [&](hid_t type, void* at, std::size_t cols) {
      if (rows(name, type, cols) != 1) throw Error(what_ + ": dataset " + name + " is not one value");
      read(name, type, at);
    };
    if constexpr (std::is_same_v<T, bool>) { std::uint8_t b = 0; one(H5T_NATIVE_UINT8, &b, 0); x = b != 0; }
    else if constexpr (std::is_same_v<T, Vec3>) one(H5T_NATIVE_DOUBLE, x.data(), 3);
    else if constexpr (numeric<T>) one(h5_type<T>::get(), &x, 0);
    else one(H5T_NATIVE_UINT8, &x, sizeof(T));
  }
  std::string bytes(const std::string& name) {
    std::string b(rows(name, H5T_NATIVE_UINT8, 0), '\0');
    read(name, H5T_NATIVE_UINT8, b.data());
    return b;
  }

 private:
  std::string what_;
  // Rows of a dataset of `cols` columns (0: one-dimensional), of the expected class and size.
  std::size_t rows(const std::string& name, hid_t type, std::size_t cols) {
    const hid_t d = H5Dopen2(id_, name.c_str(), H5P_DEFAULT);
    if (d < 0) throw Error(what_ + " has no dataset " + name + ": allowed a restart file of this program");
    const hid_t s = H5Dget_space(d), t = H5Dget_type(d);
    hsize_t dims[2] = {0, 0};
    const int rank = H5Sget_simple_extent_ndims(s);
    if (rank >= 1 && rank <= 2) H5Sget_simple_extent_dims(s, dims, nullptr);
    const bool ok = rank == (cols ? 2 : 1) && (!cols || dims[1] == cols) && H5Tget_class(t) == H5Tget_class(type) &&
                    H5Tget_size(t) == H5Tget_size(type) && dims[0] < (hsize_t(1) << 40);
    H5Tclose(t);
    H5Sclose(s);
    H5Dclose(d);
    if (!ok)
      throw Error(what_ + ": dataset " + name + " has another shape or type (" + std::to_string(dims[0]) + " x " +
                  std::to_string(dims[1]) + "): allowed a restart file of this program and model");
    return static_cast<std::size_t>(dims[0]);
  }
  void read(const std::string& name, hid_t type, void* data) {
    if (data == nullptr) return;  // an empty vector
    const hid_t d = H5Dopen2(id_, name.c_str(), H5P_DEFAULT);
    const herr_t e = d < 0 ? -1 : H5Dread(d, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data);
    if (d >= 0) H5Dclose(d);
    if (e < 0) throw Error(what_ + ": dataset " + name + " cannot be read");
  }
};

}  // namespace dem::restart
