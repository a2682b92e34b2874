// Readers of the profile inputs of a calibration; formats in include/nlrheo/calibration/profile_inputs.hpp.
#include "nlrheo/calibration/profile_inputs.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "nlrheo/calibration/block_errors.hpp"
#include "nlrheo/core/error.hpp"
#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/io/output.hpp"

namespace nlrheo::calibration {
namespace fs = std::filesystem;
namespace {

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) throw InputError(fmt::format("'{}': cannot open", p.string()));
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

const std::vector<double>& csv_column(const io::CsvTable& t, const std::string& name, const fs::path& file) {
  for (std::size_t k = 0; k < t.names.size(); ++k)
    if (t.names[k] == name) return t.columns[k];
  std::string have;
  for (const auto& n : t.names) have += (have.empty() ? "" : ", ") + n;
  throw InputError(fmt::format("'{}': missing column '{}' (columns: {})", file.string(), name, have));
}

const nlohmann::json& json_at(const nlohmann::json& j, const std::string& dotted, const fs::path& file) {
  const nlohmann::json* cur = &j;
  std::stringstream ss(dotted);
  std::string part;
  while (std::getline(ss, part, '.')) {
    if (!cur->is_object() || !cur->contains(part))
      throw InputError(fmt::format("'{}': missing key '{}'", file.string(), dotted));
    cur = &(*cur)[part];
  }
  return *cur;
}

double json_number(const nlohmann::json& j, const std::string& dotted, const fs::path& file) {
  const auto& v = json_at(j, dotted, file);
  if (!v.is_number() || !std::isfinite(v.get<double>()))
    throw InputError(fmt::format("'{}': key '{}' must be a finite number", file.string(), dotted));
  return v.get<double>();
}

ProfileData read_dem_run(const fs::path& dir) {
  const fs::path csv = dir / "profiles.csv", run = dir / "run.json";
  if (!fs::exists(csv) || !fs::exists(run))
    throw InputError(
        fmt::format("'{}': not an nlrheo dem run folder (needs profiles.csv and run.json)", dir.string()));
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(read_text(run));
  } catch (const nlohmann::json::exception& e) {
    throw InputError(fmt::format("'{}': not valid JSON ({})", run.string(), e.what()));
  }
  ProfileData p;
  p.source = dir.string(), p.format = "nlrheo_dem";
  p.H = json_number(j, "scene.cell.H", run);
  p.Delta = json_number(j, "scene.cell.Delta", run);
  // No key (a run made before the buffers had one) says nothing: the forcing is then not known.
  if (const auto& sc = j.value("scene", nlohmann::json::object()); sc.contains("buffer")) {
    const auto& g = sc.at("buffer").value("g", nlohmann::json());
    p.no_buffer_forcing = g.is_number() && g.get<double>() == 0.0;
  }
  const double st = json_number(j, "walls.shear_stress_top.mean", run);
  const double sb = json_number(j, "walls.shear_stress_bottom.mean", run);
  const double et = json_number(j, "walls.shear_stress_top.stderr", run);
  const double eb = json_number(j, "walls.shear_stress_bottom.stderr", run);
  p.tau = 0.5 * (std::fabs(st) + std::fabs(sb));
  p.tau_err = 0.5 * std::hypot(et, eb);
  const io::CsvTable t = io::read_csv(csv);
  p.z = csv_column(t, "z", csv);
  p.u = csv_column(t, "u_x", csv);
  p.u_err = csv_column(t, "u_x_err", csv);
  p.u_err_kind = "block_mean";
  if (const fs::path bf = dir / "profiles_blocks.csv"; fs::exists(bf)) {
    const io::CsvTable tb = io::read_csv(bf);
    const auto& zb = csv_column(tb, "z", bf);
    if (zb != p.z)
      throw InputError(fmt::format("'{}': its z column differs from profiles.csv's", bf.string()));
    for (std::size_t c = 0; c < tb.names.size(); ++c)
      if (tb.names[c].rfind("u_x_block", 0) == 0) p.u_blocks.push_back(tb.columns[c]);
  }
  const auto& szz = csv_column(t, "sigma_zz", csv);
  const auto& szz_err = csv_column(t, "sigma_zz_err", csv);
  double sum = 0, sum_err = 0;
  int n = 0;
  for (std::size_t k = 0; k < p.z.size(); ++k)
    if (std::fabs(p.z[k]) <= 0.5 * p.H) sum += szz[k], sum_err += szz_err[k], ++n;
  if (n == 0) throw InputError(fmt::format("'{}': no bin with |z| <= H/2 = {}", csv.string(), 0.5 * p.H));
  p.P_b = sum / n, p.P_b_err = sum_err / n;
  p.P = szz, p.P_err = szz_err;
  // Wall pressure for the forward model: the measured wall normal stresses (else the imposed P_w).
  if (j.contains("walls") && j["walls"].contains("normal_stress_top") &&
      j["walls"].contains("normal_stress_bottom"))
    p.P_w = 0.5 * (std::fabs(json_number(j, "walls.normal_stress_top.mean", run)) +
                   std::fabs(json_number(j, "walls.normal_stress_bottom.mean", run)));
  else if (j.contains("walls") && j["walls"].contains("P_w"))
    p.P_w = std::fabs(json_number(j, "walls.P_w", run));
  if (!(p.P_w > 0)) p.P_w = 0;
  return p;
}

// Common to every reader: errors from the averaging blocks when there are some (block_errors.hpp),
// then bins without a usable error (no grain entered them, or < 2 finite blocks) are dropped:
// a zero or NaN error cannot weight a fit.
ProfileData finish_profile(ProfileData p) {
  if (p.u_blocks.size() >= 2) {
    p.u_err = deviation_errors(p.u_blocks, p.z, p.H);
    p.u_err_kind = "block_deviation";
  }
  if (p.u_err.empty()) {
    p.u_err_kind = "none";
    return p;
  }
  auto drop = [](auto& v, std::size_t k) {
    if (k < v.size()) v.erase(v.begin() + static_cast<std::ptrdiff_t>(k));
  };
  for (std::size_t k = p.z.size(); k-- > 0;)
    if (!(p.u_err[k] > 0) || !std::isfinite(p.u_err[k])) {
      drop(p.z, k), drop(p.u, k), drop(p.u_err, k), drop(p.P, k), drop(p.P_err, k);
      for (auto& b : p.u_blocks) drop(b, k);
    }
  return p;
}

ProfileData read_with_metadata(const fs::path& data, const fs::path& meta) {
  ParamReader r = ParamReader::from_file(meta);
  ProfileData p;
  p.source = data.string();
  const bool is_csv = lower(data.extension().string()) == ".csv";
  p.format = r.get_choice("format", {"lammps", "csv"}, is_csv ? "csv" : "lammps");
  const bool lammps = p.format == "lammps";
  p.tau = std::fabs(r.get_double("tau"));
  p.tau_err = r.get("tau_err", 0.0, rules::non_negative);
  p.P_b = r.get("P_b", rules::positive);
  p.P_b_err = r.get("P_b_err", 0.0, rules::non_negative);
  p.H = r.get("H", rules::positive);
  p.Delta = r.get("Delta", rules::non_negative);
  p.d = r.get("d", 1.0, rules::positive);
  p.rho = r.get("rho", 1.0, rules::positive);
  const std::string zc = r.get_string("z_column", lammps ? "Coord1" : "z");
  const std::string uc = r.get_string("velocity_column", lammps ? "vx" : "u_x");
  const std::string ec = lammps ? std::string() : r.get_string("velocity_error_column", "");
  const std::string pc = r.get_string("pressure_column", "");
  if (r.has("P_w")) {
    p.P_w = r.get("P_w", rules::positive);
    if (p.P_w > p.P_b)
      r.fail("P_w", fmt::format("must be <= P_b = {} (the buffers raise P towards the bulk)", p.P_b));
  }
  const bool has_center = r.has("z_center");
  const double z_center = has_center ? r.get_double("z_center") : 0.0;
  if (r.has("file")) r.get_string("file");  // read by resolve(); mark as used
  r.finish();
  if (p.tau <= 0) throw InputError(fmt::format("'{}': tau = 0: must be != 0", meta.string()));

  if (lammps) {
    const ChunkAverage a = parse_lammps_chunk(read_text(data), data.string());
    auto find = [&](const std::string& name) -> std::size_t {
      for (std::size_t k = 0; k < a.names.size(); ++k)
        if (lower(a.names[k]) == lower(name)) return k;
      std::string have;
      for (const auto& n : a.names) have += (have.empty() ? "" : ", ") + n;
      throw InputError(
          fmt::format("'{}': missing column '{}' (columns: {}; set z_column / velocity_column in '{}')",
                      data.string(), name, have, meta.string()));
    };
    const std::size_t iz = find(zc), iu = find(uc);
    p.z = a.mean[iz], p.u = a.mean[iu], p.blocks = a.blocks;
    if (!a.stderr_.empty())
      p.u_err = a.stderr_[iu], p.u_err_kind = "block_mean", p.u_blocks = a.per_block[iu];
    if (!pc.empty()) {
      const std::size_t ip = find(pc);
      p.P = a.mean[ip];
      if (!a.stderr_.empty()) p.P_err = a.stderr_[ip];
    }
  } else {
    const io::CsvTable t = io::read_csv(data);
    p.z = csv_column(t, zc, data), p.u = csv_column(t, uc, data);
    if (!ec.empty()) p.u_err = csv_column(t, ec, data), p.u_err_kind = "column";
    if (!pc.empty()) p.P = csv_column(t, pc, data);
  }
  for (std::size_t k = 0; k < p.P.size(); ++k)
    if (!(p.P[k] > 0) || !std::isfinite(p.P[k]))
      throw InputError(fmt::format("'{}': pressure_column '{}' row {}: P = {}: must be > 0 (set in '{}')",
                                   data.string(), pc, k + 1, p.P[k], meta.string()));
  if (p.z.size() < 3)
    throw InputError(fmt::format("'{}': {} profile points: need at least 3", data.string(), p.z.size()));
  const auto [lo, hi] = std::minmax_element(p.z.begin(), p.z.end());
  const double c = has_center ? z_center : 0.5 * (*lo + *hi);
  for (auto& z : p.z) z -= c;
  if (p.u_blocks.empty() && !p.u_err.empty() &&
      std::any_of(p.u_err.begin(), p.u_err.end(), [](double e) { return !(e > 0); }))
    p.u_err.clear();  // a zero error (e.g. an empty chunk) cannot weight a fit: fit unweighted
  return p;
}

bool is_metadata(const fs::path& p) { return ends_with(p.filename().string(), ".meta.toml"); }

fs::path data_of_metadata(const fs::path& meta) {
  ParamReader r = ParamReader::from_file(meta);
  if (r.has("file")) return meta.parent_path() / r.get_string("file");
  std::string name = meta.filename().string();
  return meta.parent_path() / name.substr(0, name.size() - std::string(".meta.toml").size());
}

// The metadata of a data file: FILE.meta.toml, else STEM.meta.toml when that one names FILE (its
// `file` key, or none: `nlrheo solve` writes profile.csv with profile.meta.toml). Empty if neither.
fs::path metadata_of(const fs::path& data) {
  const fs::path full(data.string() + ".meta.toml");
  if (fs::exists(full)) return full;
  const fs::path stem = data.parent_path() / (data.stem().string() + ".meta.toml");
  if (fs::exists(stem) && fs::weakly_canonical(data_of_metadata(stem)) == fs::weakly_canonical(data))
    return stem;
  return {};
}

// A folder `nlrheo solve` wrote for a shear cell: profile.csv and profile.meta.toml.
bool is_solve_folder(const fs::path& dir) {
  return fs::is_regular_file(dir / "profile.meta.toml") && !fs::exists(dir / "run.json");
}

bool is_documentation(const fs::path& p) {
  static const std::set<std::string> ext{".md", ".txt", ".png", ".pdf", ".json", ".py", ".sh"};
  return fs::is_regular_file(p) && ext.count(lower(p.extension().string())) > 0;
}

}  // namespace

ChunkAverage parse_lammps_chunk(const std::string& text, const std::string& name) {
  ChunkAverage out;
  std::istringstream in(text);
  std::string line, last_comment;
  std::vector<std::vector<std::vector<double>>> blocks;  // [block][chunk][column]
  int lineno = 0;
  std::size_t ncol = 0;
  auto fields = [](const std::string& l) {
    std::vector<std::string> f;
    std::istringstream ls(l);
    std::string w;
    while (ls >> w) f.push_back(w);
    return f;
  };
  auto number = [&](const std::string& s, const std::string& col) {
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (end == s.c_str() || *end != '\0' || !std::isfinite(v))
      throw InputError(fmt::format("'{}':{}: column '{}' = '{}': not a number", name, lineno, col, s));
    return v;
  };
  std::size_t remaining = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const auto f = fields(line);
    if (f.empty()) continue;
    if (f[0][0] == '#') {
      if (remaining > 0)
        throw InputError(fmt::format("'{}':{}: comment inside a timestep block ({} chunk rows missing)", name,
                                     lineno, remaining));
      last_comment = line;
      continue;
    }
    if (out.names.empty()) {
      auto words = fields(last_comment.substr(last_comment.find('#') + 1));
      if (words.size() < 3)
        throw InputError(
            fmt::format("'{}': no '# Chunk Coord1 Ncount ...' header comment naming the columns", name));
      out.names = words, ncol = words.size();
    }
    if (remaining == 0) {
      if (f.size() != 3)
        throw InputError(
            fmt::format("'{}':{}: expected a timestep line 'timestep Nchunks total_count', got {} fields",
                        name, lineno, f.size()));
      const double nchunks = number(f[1], "Nchunks");
      if (!(nchunks >= 1) || nchunks != std::floor(nchunks))
        throw InputError(
            fmt::format("'{}':{}: column 'Nchunks' = '{}': must be a positive integer", name, lineno, f[1]));
      remaining = static_cast<std::size_t>(nchunks);
      if (!blocks.empty() && blocks.front().size() != remaining)
        throw InputError(fmt::format("'{}':{}: {} chunks, the first timestep had {}", name, lineno, remaining,
                                     blocks.front().size()));
      blocks.emplace_back();
      continue;
    }
    if (f.size() != ncol)
      throw InputError(
          fmt::format("'{}':{}: {} fields, the header names {} columns", name, lineno, f.size(), ncol));
    std::vector<double> row(ncol);
    for (std::size_t c = 0; c < ncol; ++c) row[c] = number(f[c], out.names[c]);
    blocks.back().push_back(std::move(row));
    --remaining;
  }
  if (remaining > 0)
    throw InputError(
        fmt::format("'{}': truncated: last timestep block lacks {} chunk rows", name, remaining));
  if (blocks.empty()) throw InputError(fmt::format("'{}': no timestep block", name));
  const std::size_t nb = blocks.size(), nch = blocks.front().size();
  out.blocks = static_cast<int>(nb);
  out.mean.assign(ncol, std::vector<double>(nch, 0.0));
  for (const auto& b : blocks)
    for (std::size_t k = 0; k < nch; ++k)
      for (std::size_t c = 0; c < ncol; ++c) out.mean[c][k] += b[k][c] / static_cast<double>(nb);
  if (nb >= 2) {
    out.stderr_.assign(ncol, std::vector<double>(nch, 0.0));
    for (const auto& b : blocks)
      for (std::size_t k = 0; k < nch; ++k)
        for (std::size_t c = 0; c < ncol; ++c) {
          const double d = b[k][c] - out.mean[c][k];
          out.stderr_[c][k] += d * d;
        }
    for (auto& col : out.stderr_)
      for (auto& v : col) v = std::sqrt(v / static_cast<double>((nb - 1) * nb));
  }
  out.per_block.assign(ncol, std::vector<std::vector<double>>(nb, std::vector<double>(nch)));
  for (std::size_t b = 0; b < nb; ++b)
    for (std::size_t k = 0; k < nch; ++k)
      for (std::size_t c = 0; c < ncol; ++c) out.per_block[c][b][k] = blocks[b][k][c];
  return out;
}

ProfileData read_profile(const fs::path& input) {
  if (fs::is_directory(input) && is_solve_folder(input)) {
    const fs::path meta = input / "profile.meta.toml", data = data_of_metadata(meta);
    if (!fs::exists(data))
      throw InputError(fmt::format("'{}': data file '{}' not found", meta.string(), data.string()));
    ProfileData p = read_with_metadata(data, meta);
    p.source = input.string();  // the folder names the case
    return finish_profile(std::move(p));
  }
  if (fs::is_directory(input)) return finish_profile(read_dem_run(input));
  if (!fs::exists(input)) throw InputError(fmt::format("'{}': no such file or folder", input.string()));
  if (is_metadata(input)) {
    const fs::path data = data_of_metadata(input);
    if (!fs::exists(data))
      throw InputError(fmt::format("'{}': data file '{}' not found", input.string(), data.string()));
    return finish_profile(read_with_metadata(data, input));
  }
  const fs::path meta = metadata_of(input);
  if (meta.empty())
    throw InputError(
        fmt::format("'{}': no metadata file '{}' (keys tau, P_b, H, Delta; see nlrheo calibrate --help)",
                    input.string(), input.string() + ".meta.toml"));
  return finish_profile(read_with_metadata(input, meta));
}

std::vector<ProfileData> read_profile_inputs(const std::vector<fs::path>& inputs,
                                             std::vector<std::string>* skipped) {
  std::vector<fs::path> resolved;
  std::set<std::string> seen;
  for (const auto& in : inputs) {
    fs::path key;
    if (fs::is_directory(in) && is_solve_folder(in)) {
      key = data_of_metadata(in / "profile.meta.toml");  // the folder and its profile.csv count once
    } else if (fs::is_directory(in)) {
      key = in;
    } else if (is_metadata(in)) {
      key = data_of_metadata(in);
    } else if (fs::exists(in) && is_documentation(in) && metadata_of(in).empty()) {
      if (skipped)
        skipped->push_back(fmt::format("'{}': not a profile (documentation or image): skipped", in.string()));
      continue;
    } else {
      key = in;
    }
    const std::string canon = fs::weakly_canonical(key).string();
    if (!seen.insert(canon).second) continue;
    resolved.push_back(in);
  }
  if (resolved.empty()) throw InputError("no profile among the inputs");
  std::vector<ProfileData> out;
  for (const auto& p : resolved) out.push_back(read_profile(p));
  return out;
}

}  // namespace nlrheo::calibration
