#include "nlrheo/dem/checkpoint.hpp"

#include <cstring>
#include <fstream>
#include <iterator>
#include <type_traits>

#include <fmt/format.h>

#include "nlrheo/core/error.hpp"
#include "nlrheo/io/output.hpp"

namespace nlrheo::dem {

namespace {
constexpr char kMagic[16] = {'N', 'L', 'R', 'H', 'E', 'O', '-', 'D', 'E', 'M', '-', 'C', 'K', 'P', 'T', '\n'};
constexpr std::uint32_t kFormat = 1;

static_assert(sizeof(std::size_t) == 8, "the format stores grain counts as 64-bit integers");
static_assert(sizeof(GrainType) == sizeof(std::int32_t), "the format stores a grain type as a 32-bit int");

/// Appends values in the checkpoint format: a trivially copyable value as its bytes (a grain
/// type as its int), a bool as one byte, a string or a vector as its 64-bit length and then its
/// elements.
struct Writer {
  std::string out;
  template <class... T>
  void operator()(const T&... v) {
    (put(v), ...);
  }
  template <class T>
  void put(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    out.append(reinterpret_cast<const char*>(&v), sizeof v);
  }
  void put(bool b) { put<std::uint8_t>(b ? 1 : 0); }
  void put(const std::string& s) {
    put<std::uint64_t>(s.size());
    out.append(s);
  }
  template <class T>
  void put(const std::vector<T>& v) {
    put<std::uint64_t>(v.size());
    if constexpr (std::is_same_v<T, std::string>) {
      for (const auto& s : v) put(s);
    } else {
      static_assert(std::is_trivially_copyable_v<T>);
      out.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
    }
  }
};

/// Reads what Writer wrote, checking every length against the bytes left.
struct Reader {
  const std::string& in;
  std::size_t pos = 0;
  std::string file;
  [[noreturn]] void truncated() const {
    throw InputError(fmt::format("{}: checkpoint is truncated or corrupt", file));
  }
  template <class... T>
  void operator()(T&... v) {
    (get(v), ...);
  }
  template <class T>
  void get(T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    if (pos + sizeof(T) > in.size()) truncated();
    std::memcpy(&v, in.data() + pos, sizeof v);
    pos += sizeof v;
  }
  void get(bool& b) {
    std::uint8_t byte = 0;
    get(byte);
    b = byte != 0;
  }
  void get(std::string& s) {
    std::uint64_t n = 0;
    get(n);
    if (n > in.size() - pos) truncated();
    s = in.substr(pos, n);
    pos += n;
  }
  template <class T>
  void get(std::vector<T>& v) {
    std::uint64_t n = 0;
    get(n);
    v.clear();
    if constexpr (std::is_same_v<T, std::string>) {
      // Each string takes at least its 8-byte length: a corrupt count fails here, before resize.
      if (n > (in.size() - pos) / sizeof(std::uint64_t)) truncated();
      v.resize(n);
      for (auto& s : v) get(s);
    } else {
      static_assert(std::is_trivially_copyable_v<T>);
      if (n > (in.size() - pos) / sizeof(T)) truncated();
      v.resize(n);
      // An empty vector's data() may be null, and memcpy from or to null is undefined even
      // for 0 bytes (UBSan stops there): a checkpoint can hold empty ones, e.g. no contact history.
      if (n > 0) std::memcpy(v.data(), in.data() + pos, n * sizeof(T));
      pos += n * sizeof(T);
    }
  }
};

/// The file's fields after its header, in file order, for both directions (a Writer on a const
/// Checkpoint, a Reader on one to fill): one list, so writing and reading cannot drift apart.
/// Only a geometry's own state follows, when it keeps one (see write_checkpoint).
template <class Archive, class C>
void transfer(Archive& a, C& c) {
  auto& s = c.state;
  a(c.version, c.scene_text, c.scene_name, c.scene_dir, c.overrides, s.Lx, s.Lz);
  a(s.x, s.z, s.vx, s.vz, s.w, s.fx, s.fz, s.tq, s.r, s.x_ref, s.z_ref, s.type);
  a(s.n_free, s.n_bottom, s.n_top, s.bottom_vx, s.top_vx, s.top_vz, s.top_dz, s.history, s.step);
  a(s.forces_valid, s.sum_top_fz, s.sum_top_fx, s.sum_bottom_fx, s.sum_steps);
  a(c.transient_steps, c.total_steps, c.sample_steps, c.averaging, c.accumulator, c.wall_seconds);
}
}  // namespace

void write_checkpoint(const std::filesystem::path& path, const Checkpoint& c) {
  Writer w;
  w.out.append(kMagic, sizeof kMagic);
  w.put(kFormat);
  transfer(w, c);
  // Only when a geometry keeps one, so that shear-cell checkpoints are as before.
  if (!c.geometry_state.empty()) w.put(c.geometry_state);
  io::write_file_atomic(path, w.out);
}

Checkpoint read_checkpoint(const std::filesystem::path& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError(fmt::format("{}: no checkpoint to resume from", path.string()));
  const std::string data((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  Reader r{data, 0, path.string()};
  if (data.size() < sizeof kMagic || std::memcmp(data.data(), kMagic, sizeof kMagic) != 0)
    throw InputError(fmt::format("{}: not an nlrheo DEM checkpoint", path.string()));
  r.pos = sizeof kMagic;
  std::uint32_t format = 0;
  r.get(format);
  if (format != kFormat)
    throw InputError(fmt::format("{}: checkpoint format {} is not the supported format {}", path.string(),
                                 format, kFormat));
  Checkpoint c;
  transfer(r, c);
  if (r.pos < data.size()) r.get(c.geometry_state);
  const State& s = c.state;
  const std::size_t n = s.x.size();
  for (const auto* v : {&s.z, &s.vx, &s.vz, &s.w, &s.fx, &s.fz, &s.tq, &s.r})
    if (v->size() != n) r.truncated();
  if (s.type.size() != n || s.n_free + s.n_bottom + s.n_top != n) r.truncated();
  return c;
}

}  // namespace nlrheo::dem
