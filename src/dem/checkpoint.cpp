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

struct Writer {
  std::string out;
  template <class T>
  void put(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    out.append(reinterpret_cast<const char*>(&v), sizeof v);
  }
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

struct Reader {
  const std::string& in;
  std::size_t pos = 0;
  std::string file;
  [[noreturn]] void truncated() const {
    throw InputError(fmt::format("{}: checkpoint is truncated or corrupt", file));
  }
  template <class T>
  T get() {
    static_assert(std::is_trivially_copyable_v<T>);
    if (pos + sizeof(T) > in.size()) truncated();
    T v;
    std::memcpy(&v, in.data() + pos, sizeof v);
    pos += sizeof v;
    return v;
  }
  std::string str() {
    const auto n = get<std::uint64_t>();
    if (n > in.size() - pos) truncated();
    std::string s = in.substr(pos, n);
    pos += n;
    return s;
  }
  template <class T>
  std::vector<T> vec() {
    const auto n = get<std::uint64_t>();
    std::vector<T> v;
    if constexpr (std::is_same_v<T, std::string>) {
      for (std::uint64_t k = 0; k < n; ++k) v.push_back(str());
    } else {
      if (n > (in.size() - pos) / sizeof(T)) truncated();
      v.resize(n);
      // An empty vector's data() may be null, and memcpy from or to null is undefined even
      // for 0 bytes (UBSan stops there): a checkpoint can hold empty ones, e.g. no contact history.
      if (n > 0) std::memcpy(v.data(), in.data() + pos, n * sizeof(T));
      pos += n * sizeof(T);
    }
    return v;
  }
};
}  // namespace

void write_checkpoint(const std::filesystem::path& path, const Checkpoint& c) {
  Writer w;
  w.out.append(kMagic, sizeof kMagic);
  w.put(kFormat);
  w.put(c.version);
  w.put(c.scene_text);
  w.put(c.scene_name);
  w.put(c.scene_dir);
  w.put(c.overrides);
  const State& s = c.state;
  w.put(s.Lx);
  w.put(s.Lz);
  for (const auto* v : {&s.x, &s.z, &s.vx, &s.vz, &s.w, &s.fx, &s.fz, &s.tq, &s.r, &s.x_ref, &s.z_ref})
    w.put(*v);
  std::vector<std::int32_t> types;
  for (auto t : s.type) types.push_back(static_cast<std::int32_t>(t));
  w.put(types);
  w.put<std::uint64_t>(s.n_free);
  w.put<std::uint64_t>(s.n_bottom);
  w.put<std::uint64_t>(s.n_top);
  w.put(s.bottom_vx);
  w.put(s.top_vx);
  w.put(s.top_vz);
  w.put(s.top_dz);
  w.put(s.history);
  w.put(s.step);
  w.put<std::uint8_t>(s.forces_valid ? 1 : 0);
  w.put(s.sum_top_fz);
  w.put(s.sum_top_fx);
  w.put(s.sum_bottom_fx);
  w.put(s.sum_steps);
  w.put(c.transient_steps);
  w.put(c.total_steps);
  w.put(c.sample_steps);
  w.put<std::uint8_t>(c.averaging ? 1 : 0);
  w.put(c.accumulator);
  w.put(c.wall_seconds);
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
  const auto format = r.get<std::uint32_t>();
  if (format != kFormat)
    throw InputError(fmt::format("{}: checkpoint format {} is not the supported format {}", path.string(),
                                 format, kFormat));
  Checkpoint c;
  c.version = r.str();
  c.scene_text = r.str();
  c.scene_name = r.str();
  c.scene_dir = r.str();
  c.overrides = r.vec<std::string>();
  State& s = c.state;
  s.Lx = r.get<double>();
  s.Lz = r.get<double>();
  for (auto* v : {&s.x, &s.z, &s.vx, &s.vz, &s.w, &s.fx, &s.fz, &s.tq, &s.r, &s.x_ref, &s.z_ref})
    *v = r.vec<double>();
  for (auto t : r.vec<std::int32_t>()) s.type.push_back(static_cast<GrainType>(t));
  s.n_free = r.get<std::uint64_t>();
  s.n_bottom = r.get<std::uint64_t>();
  s.n_top = r.get<std::uint64_t>();
  s.bottom_vx = r.get<double>();
  s.top_vx = r.get<double>();
  s.top_vz = r.get<double>();
  s.top_dz = r.get<double>();
  s.history = r.vec<State::History>();
  s.step = r.get<std::uint64_t>();
  s.forces_valid = r.get<std::uint8_t>() != 0;
  s.sum_top_fz = r.get<double>();
  s.sum_top_fx = r.get<double>();
  s.sum_bottom_fx = r.get<double>();
  s.sum_steps = r.get<std::uint64_t>();
  c.transient_steps = r.get<std::uint64_t>();
  c.total_steps = r.get<std::uint64_t>();
  c.sample_steps = r.get<std::uint64_t>();
  c.averaging = r.get<std::uint8_t>() != 0;
  c.accumulator = r.vec<double>();
  c.wall_seconds = r.get<double>();
  if (r.pos < data.size()) c.geometry_state = r.vec<double>();
  const std::size_t n = s.x.size();
  for (const auto* v : {&s.z, &s.vx, &s.vz, &s.w, &s.fx, &s.fz, &s.tq, &s.r})
    if (v->size() != n) r.truncated();
  if (s.type.size() != n || s.n_free + s.n_bottom + s.n_top != n) r.truncated();
  return c;
}

}  // namespace nlrheo::dem
