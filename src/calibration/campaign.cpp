#include "nlrheo/calibration/campaign.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include <fmt/format.h>

#include "nlrheo/calibration/rate_windows.hpp"
#include "nlrheo/core/error.hpp"
#include "nlrheo/core/version.hpp"
#include "nlrheo/io/output.hpp"
#include "nlrheo/scene/param_reader.hpp"

namespace nlrheo::calibration {
namespace fs = std::filesystem;
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kAtYield = 1e-9;  // |Y_b - 1| below this: l diverges, no nu information
// A sinh fit's gamma_dot_inf this many standard errors from 0 below yield is flagged: the
// theory has none there (issue 14).
constexpr double kBelowYieldSigma = 3.0;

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
    throw InputError(fmt::format("'{}': not an nlrheo dem run folder (needs profiles.csv and run.json)", dir.string()));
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
    if (zb != p.z) throw InputError(fmt::format("'{}': its z column differs from profiles.csv's", bf.string()));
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
  if (j.contains("walls") && j["walls"].contains("normal_stress_top") && j["walls"].contains("normal_stress_bottom"))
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
  p.tau_err = r.non_negative("tau_err", r.get_double("tau_err", 0.0));
  p.P_b = r.positive("P_b", r.get_double("P_b"));
  p.P_b_err = r.non_negative("P_b_err", r.get_double("P_b_err", 0.0));
  p.H = r.positive("H", r.get_double("H"));
  p.Delta = r.non_negative("Delta", r.get_double("Delta"));
  p.d = r.positive("d", r.get_double("d", 1.0));
  p.rho = r.positive("rho", r.get_double("rho", 1.0));
  const std::string zc = r.get_string("z_column", lammps ? "Coord1" : "z");
  const std::string uc = r.get_string("velocity_column", lammps ? "vx" : "u_x");
  const std::string ec = lammps ? std::string() : r.get_string("velocity_error_column", "");
  const std::string pc = r.get_string("pressure_column", "");
  if (r.has("P_w")) {
    p.P_w = r.positive("P_w", r.get_double("P_w"));
    if (p.P_w > p.P_b) r.fail("P_w", fmt::format("must be <= P_b = {} (the buffers raise P towards the bulk)", p.P_b));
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
      throw InputError(fmt::format("'{}': missing column '{}' (columns: {}; set z_column / velocity_column in '{}')",
                                   data.string(), name, have, meta.string()));
    };
    const std::size_t iz = find(zc), iu = find(uc);
    p.z = a.mean[iz], p.u = a.mean[iu], p.blocks = a.blocks;
    if (!a.stderr_.empty()) p.u_err = a.stderr_[iu], p.u_err_kind = "block_mean", p.u_blocks = a.per_block[iu];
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
      throw InputError(fmt::format("'{}': pressure_column '{}' row {}: P = {}: must be > 0 (set in '{}')", data.string(), pc,
                                   k + 1, p.P[k], meta.string()));
  if (p.z.size() < 3) throw InputError(fmt::format("'{}': {} profile points: need at least 3", data.string(), p.z.size()));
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
      if (remaining > 0) throw InputError(fmt::format("'{}':{}: comment inside a timestep block ({} chunk rows missing)", name, lineno, remaining));
      last_comment = line;
      continue;
    }
    if (out.names.empty()) {
      auto words = fields(last_comment.substr(last_comment.find('#') + 1));
      if (words.size() < 3)
        throw InputError(fmt::format("'{}': no '# Chunk Coord1 Ncount ...' header comment naming the columns", name));
      out.names = words, ncol = words.size();
    }
    if (remaining == 0) {
      if (f.size() != 3)
        throw InputError(fmt::format("'{}':{}: expected a timestep line 'timestep Nchunks total_count', got {} fields", name, lineno, f.size()));
      const double nchunks = number(f[1], "Nchunks");
      if (!(nchunks >= 1) || nchunks != std::floor(nchunks))
        throw InputError(fmt::format("'{}':{}: column 'Nchunks' = '{}': must be a positive integer", name, lineno, f[1]));
      remaining = static_cast<std::size_t>(nchunks);
      if (!blocks.empty() && blocks.front().size() != remaining)
        throw InputError(fmt::format("'{}':{}: {} chunks, the first timestep had {}", name, lineno, remaining, blocks.front().size()));
      blocks.emplace_back();
      continue;
    }
    if (f.size() != ncol)
      throw InputError(fmt::format("'{}':{}: {} fields, the header names {} columns", name, lineno, f.size(), ncol));
    std::vector<double> row(ncol);
    for (std::size_t c = 0; c < ncol; ++c) row[c] = number(f[c], out.names[c]);
    blocks.back().push_back(std::move(row));
    --remaining;
  }
  if (remaining > 0) throw InputError(fmt::format("'{}': truncated: last timestep block lacks {} chunk rows", name, remaining));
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
  if (fs::is_directory(input)) return finish_profile(read_dem_run(input));
  if (!fs::exists(input)) throw InputError(fmt::format("'{}': no such file or folder", input.string()));
  if (is_metadata(input)) {
    const fs::path data = data_of_metadata(input);
    if (!fs::exists(data)) throw InputError(fmt::format("'{}': data file '{}' not found", input.string(), data.string()));
    return finish_profile(read_with_metadata(data, input));
  }
  const fs::path meta = fs::path(input.string() + ".meta.toml");
  if (!fs::exists(meta))
    throw InputError(fmt::format("'{}': no metadata file '{}' (keys tau, P_b, H, Delta; see nlrheo calibrate --help)",
                                 input.string(), meta.string()));
  return finish_profile(read_with_metadata(input, meta));
}

std::vector<ProfileData> read_profile_inputs(const std::vector<fs::path>& inputs, std::vector<std::string>* skipped) {
  std::vector<fs::path> resolved;
  std::set<std::string> seen;
  for (const auto& in : inputs) {
    fs::path key;
    if (fs::is_directory(in)) {
      key = in;
    } else if (is_metadata(in)) {
      key = data_of_metadata(in);
    } else if (fs::exists(in) && is_documentation(in) && !fs::exists(fs::path(in.string() + ".meta.toml"))) {
      if (skipped) skipped->push_back(fmt::format("'{}': not a profile (documentation or image): skipped", in.string()));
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

namespace {

struct MuSelection {
  MuFit fit;
  std::vector<std::size_t> set;
  int rounds = 0;
  bool weighted = false;
};

MuFit fit_subset(const std::vector<ProfileResult>& pr, const std::vector<std::size_t>& set,
                 const std::optional<double>& fixed_alpha, const MuFit* previous, bool weighted) {
  std::vector<double> I, mu, sig;
  for (std::size_t k : set) {
    I.push_back(pr[k].I), mu.push_back(pr[k].mu);
    if (weighted) {
      // Effective variance: the error of I enters through the slope of the law.
      double slope = 0;
      if (previous) slope = previous->alpha.value * previous->b.value * std::pow(pr[k].I, previous->alpha.value - 1);
      sig.push_back(std::hypot(pr[k].mu_err, slope * pr[k].I_err));
    }
  }
  if (weighted && std::any_of(sig.begin(), sig.end(), [](double s) { return !(s > 0) || !std::isfinite(s); })) sig.clear();
  return fit_mu_power_law(I, mu, sig, fixed_alpha);
}

// Weighted least-squares line y = a + g x: the two straight-line fits below (a linear bulk, the
// divergence in log-log). ok = false for fewer than 2 points or coincident x.
struct WeightedLine {
  bool ok = false;
  double slope = 0, intercept = 0, slope_variance = 0, chi2 = 0;  // slope_variance for unit-weight noise
};

WeightedLine fit_weighted_line(const std::vector<double>& x, const std::vector<double>& y, const std::vector<double>& w) {
  WeightedLine l;
  double S = 0, Sx = 0, Sxx = 0, Sy = 0, Sxy = 0;
  for (std::size_t k = 0; k < x.size(); ++k)
    S += w[k], Sx += w[k] * x[k], Sxx += w[k] * x[k] * x[k], Sy += w[k] * y[k], Sxy += w[k] * x[k] * y[k];
  const double D = S * Sxx - Sx * Sx;
  if (x.size() < 2 || !(D > 0)) return l;
  l.ok = true;
  l.slope = (S * Sxy - Sx * Sy) / D;
  l.intercept = (Sxx * Sy - Sx * Sxy) / D;
  l.slope_variance = S / D;
  for (std::size_t k = 0; k < x.size(); ++k) {
    const double r = y[k] - l.intercept - l.slope * x[k];
    l.chi2 += r * r * w[k];
  }
  return l;
}

struct BulkSlope {
  double slope = 0, error = 0;
  std::size_t points = 0;
};

// Straight line u = a + g z over |z| <= H/2, weighted by u_err (unweighted if empty); the error
// is scaled by sqrt(chi2/dof) when that exceeds 1 (scatter beyond the errors).
BulkSlope bulk_slope(const std::vector<double>& z, const std::vector<double>& u, const std::vector<double>& u_err, double H) {
  std::vector<double> x, y, w;
  for (std::size_t k = 0; k < z.size(); ++k)
    if (std::fabs(z[k]) <= 0.5 * H)
      x.push_back(z[k]), y.push_back(u[k]), w.push_back(u_err.empty() ? 1.0 : 1.0 / (u_err[k] * u_err[k]));
  BulkSlope b;
  b.points = x.size();
  const WeightedLine l = fit_weighted_line(x, y, w);
  if (b.points < 3 || !l.ok) {
    b.slope = b.error = std::numeric_limits<double>::quiet_NaN();
    return b;
  }
  b.slope = l.slope;
  const double red = l.chi2 / static_cast<double>(b.points - 2);
  b.error = std::sqrt(l.slope_variance) * (u_err.empty() ? std::sqrt(red) : std::sqrt(std::max(1.0, red)));
  return b;
}

// Weighted line through (ln|Y-1|, ln l); see DivergenceFit.
DivergenceFit fit_divergence(const std::vector<double>& Y, const std::vector<double>& ell, const std::vector<double>& ell_err) {
  std::vector<double> x, y, w;
  for (std::size_t k = 0; k < Y.size(); ++k)
    x.push_back(std::log(std::fabs(Y[k] - 1))), y.push_back(std::log(ell[k])),
        w.push_back(ell_err.empty() ? 1.0 : std::pow(ell[k] / ell_err[k], 2));
  DivergenceFit d;
  d.points = Y.size();
  const WeightedLine l = fit_weighted_line(x, y, w);
  if (!l.ok) {
    d.exponent = d.exponent_err = d.prefactor = d.chi2 = std::numeric_limits<double>::quiet_NaN();
    return d;
  }
  d.exponent = l.slope, d.prefactor = std::exp(l.intercept), d.chi2 = l.chi2;
  d.exponent_err = d.points == 2 ? 0.0 : std::sqrt(l.slope_variance);
  if (ell_err.empty() && d.points > 2) d.exponent_err *= std::sqrt(d.chi2 / static_cast<double>(d.points - 2));
  return d;
}

}  // namespace

namespace {
CampaignResult finish_calibration(CampaignResult res, const std::vector<bool>& has_errors,
                                  const CampaignOptions& options);
}  // namespace

CampaignResult calibrate(const std::vector<ProfileData>& profiles, const CampaignOptions& options) {
  CampaignResult res;
  std::vector<bool> has_errors;
  for (const auto& p : profiles) {
    ProfileResult r;
    r.source = p.source, r.tau = p.tau, r.P_b = p.P_b, r.H = p.H, r.Delta = p.Delta;
    r.u_err_kind = p.u_err_kind;
    r.mu = p.tau / p.P_b;
    r.mu_err = r.mu * std::hypot(p.tau_err / p.tau, p.P_b_err / p.P_b);
    try {
      r.fit = fit_sinh_profile(p.z, p.u, p.u_err, p.H);
    } catch (const InputError& e) {
      throw InputError(fmt::format("'{}': {}", p.source, e.what()));
    }
    r.ell_err = r.fit.ell_err, r.gamma_dot_inf_err = r.fit.gamma_dot_inf_err;
    if (p.u_blocks.size() >= 2 && r.fit.converged) {
      r.bootstrap = bootstrap_sinh_fit(p.z, p.u_blocks, p.u_err, p.H);
      // The larger error: the fit's assumes independent bins, the bootstrap is coarse with few blocks.
      if (std::isfinite(r.bootstrap.ell_err)) r.ell_err = std::max(r.ell_err, r.bootstrap.ell_err);
      if (std::isfinite(r.bootstrap.gamma_dot_inf_err))
        r.gamma_dot_inf_err = std::max(r.gamma_dot_inf_err, r.bootstrap.gamma_dot_inf_err);
    }
    const double scale = p.d / std::sqrt(p.P_b / p.rho);
    r.I = std::fabs(r.fit.gamma_dot_inf) * scale;
    r.I_err = r.gamma_dot_inf_err * scale;
    // Degenerate here means l > H/2, l below the bin spacing, or no fit: fit_sinh_profile's own flag also fires for
    // |corr(gd, l)| > 0.99, which a precise small-amplitude profile reaches with l still
    // determined to 1e-7; that is reported as "correlated", not excluded.
    // A length below the data's spacing is not resolved by the profile either (a DEM profile
    // with a kink at the bulk edge gives l -> 0).
    const double spacing = min_bin_spacing(p.z);
    const bool unresolved = r.fit.converged && r.fit.ell < spacing;
    r.degenerate = !r.fit.converged || !(r.fit.ell <= 0.5 * p.H) || unresolved;
    if (!r.fit.converged) r.flags.push_back("fit_failed");
    if (unresolved) r.flags.push_back("unresolved");
    if (r.degenerate) r.flags.push_back("degenerate");
    if (unresolved || (!(r.fit.ell <= 0.5 * p.H) && !std::isnan(r.fit.ell))) {
      // l > H/2 or l below the spacing: either way the bulk is a straight line within its
      // errors (boundary layers wider than the bulk, or thinner than a bin), and the fixed-edge
      // sinh form does not pin gd_inf (for l > H/2 only (u_edge - gd H/2)/l^2 is determined,
      // and it is ~0). A linear bulk has gd_inf = its slope: I from a weighted straight line
      // over |z| <= H/2.
      const BulkSlope bs = bulk_slope(p.z, p.u, p.u_err, p.H);
      if (bs.points >= 3 && std::isfinite(bs.slope) && std::isfinite(bs.error)) {
        r.linear_bulk = true;
        r.I = std::fabs(bs.slope) * scale, r.I_err = bs.error * scale;
        r.flags.push_back("linear_bulk");
      }
    }
    if (r.fit.correlated) r.flags.push_back("correlated");
    has_errors.push_back(!p.u_err.empty() || r.mu_err > 0);
    res.profiles.push_back(std::move(r));
  }
  auto& pr = res.profiles;
  if (options.given_law) {
    // mu(I) given: no selection, no fit; its covariance as given (zero when unknown).
    const PowerLaw& g = *options.given_law;
    const Eigen::Matrix3d& C = options.given_law_covariance;
    auto sd = [&](int k) { return std::sqrt(std::max(0.0, C(k, k))); };
    res.mu_fit.mu_c = {g.mu_c, sd(0)}, res.mu_fit.b = {g.b, sd(1)}, res.mu_fit.alpha = {g.alpha, sd(2)};
    res.mu_fit.covariance = C;
    res.mu_fit.converged = true;
    res.mu_fit.message = fmt::format("given ({}), not fitted", options.given_law_source);
    return finish_calibration(std::move(res), has_errors, options);
  }
  const std::size_t n_free = options.fixed_alpha ? 2 : 3;

  // --- mu(I) on the above-yield points (selection documented in the header) ---
  std::vector<std::size_t> candidates;
  for (std::size_t k = 0; k < pr.size(); ++k)
    if ((pr[k].fit.converged || pr[k].linear_bulk) && pr[k].I > 0 && std::isfinite(pr[k].I) &&
        (options.include_degenerate || !pr[k].degenerate || pr[k].linear_bulk))
      candidates.push_back(k);
  std::sort(candidates.begin(), candidates.end(), [&](std::size_t a, std::size_t b) { return pr[a].mu > pr[b].mu; });
  if (candidates.size() < n_free + 1)
    throw InputError(fmt::format("{} usable profiles for mu(I) (flowing, non-degenerate fit): need at least {}{}",
                                 candidates.size(), n_free + 1,
                                 options.include_degenerate ? "" : " (--include-degenerate uses degenerate fits too)"));
  const bool weighted = std::all_of(candidates.begin(), candidates.end(), [&](std::size_t k) { return has_errors[k]; });
  // Grow the set from the top by mu: start from the fewest points that determine the law (the
  // n_free + 1 of highest mu, the surest to be above yield), then add the next point by mu while
  // it lies above the current fit's mu_c, refitting each time; finally drop from the bottom any
  // point the last fit puts below mu_c. Why not "every point above mu_c" from half the points:
  // a creeping below-yield run has a small I with a small error too (gd_inf ~ 1e-4 in our DEM);
  // once inside the starting set it drags mu_c below its own mu and stays. Why not a fixed top
  // set: repeated runs at the highest stresses cluster in I and leave the law undetermined.
  // The start: the fewest top points that determine the law. Repeated runs at the highest
  // stresses can cluster in I, and a fit of n_free + 1 such points can run to mu_c ~ 1e-14 with
  // an infinite error (seen on the symmetric-cell DEM campaign); the start then takes the next
  // point by mu until the fit has a finite mu_c error (an exact fit may report NaN: accepted).
  auto determined = [&](const MuFit& f) {
    return f.converged && f.mu_c.value > 0 && !std::isinf(f.mu_c.error);
  };
  std::size_t start = options.all_flowing ? candidates.size() : n_free + 1;
  std::vector<std::size_t> set(candidates.begin(), candidates.begin() + static_cast<std::ptrdiff_t>(start));
  MuFit fit = fit_subset(pr, set, options.fixed_alpha, nullptr, weighted);
  int rounds = 1;
  while (!determined(fit) && start < candidates.size()) {
    set.push_back(candidates[start++]);
    fit = fit_subset(pr, set, options.fixed_alpha, nullptr, weighted);
    ++rounds;
  }
  for (std::size_t i = start; i < candidates.size(); ++i) {
    if (!(pr[candidates[i]].mu > fit.mu_c.value)) break;
    std::vector<std::size_t> trial = set;
    trial.push_back(candidates[i]);
    const MuFit f = fit_subset(pr, trial, options.fixed_alpha, &fit, weighted);
    ++rounds;
    if (!f.converged) {
      res.warnings.push_back(fmt::format("mu(I) fit with '{}' added did not converge: kept {} points",
                                         pr[candidates[i]].source, set.size()));
      break;
    }
    set = std::move(trial), fit = f;
  }
  while (!options.all_flowing && set.size() > start && !(pr[set.back()].mu > fit.mu_c.value)) {
    set.pop_back();
    fit = fit_subset(pr, set, options.fixed_alpha, &fit, weighted);
    ++rounds;
  }
  std::sort(set.begin(), set.end());
  const int selection_rounds = rounds;
  if (weighted) fit = fit_subset(pr, set, options.fixed_alpha, &fit, weighted);  // weights from the final law
  if (!fit.converged) throw NumericalError("mu(I) fit did not converge: " + fit.message);
  res.mu_fit = fit, res.selection_rounds = selection_rounds;
  for (std::size_t k : set) pr[k].in_mu_fit = true;
  return finish_calibration(std::move(res), has_errors, options);
}

namespace {
// Steps 3 on: everything that needs the law (fitted or given): Y_b, the flags, nu from l(Y_b).
CampaignResult finish_calibration(CampaignResult res, const std::vector<bool>& has_errors,
                                  const CampaignOptions& options) {
  auto& pr = res.profiles;
  const MuFit& fit = res.mu_fit;
  // --- flags that need the law: Y_b, the linear window ---
  const PowerLaw law{fit.mu_c.value, fit.b.value, fit.alpha.value};
  for (auto& r : pr) {
    r.Y_b = r.mu / law.mu_c;
    r.linear_window = std::fabs(r.Y_b - 1) < kAtYield ? kInf : linear_window_measure(r.fit, law, r.Y_b, r.P_b);
    r.nonlinear = !(r.linear_window <= options.linear_window_max);
    if (r.nonlinear) r.flags.push_back("nonlinear");
    if (std::fabs(r.Y_b - 1) < kAtYield) r.flags.push_back("at_yield");
    // Below yield the theory has no bulk rate: a sinh fit that finds one reads a creep floor.
    if (r.Y_b < 1 && r.fit.converged && !r.degenerate &&
        std::fabs(r.fit.gamma_dot_inf) > kBelowYieldSigma * r.gamma_dot_inf_err)
      r.flags.push_back("gamma_dot_inf_below_yield");
  }

  // --- nu from l(Y_b) ---
  std::vector<std::size_t> nu_set;
  for (std::size_t k = 0; k < pr.size(); ++k) {
    const auto& r = pr[k];
    if (!r.fit.converged || std::fabs(r.Y_b - 1) < kAtYield || !(r.fit.ell > 0) || !std::isfinite(r.fit.ell)) continue;
    if (!options.include_degenerate && (r.degenerate || r.nonlinear)) continue;
    nu_set.push_back(k);
  }
  const bool nu_weighted = std::all_of(nu_set.begin(), nu_set.end(), [&](std::size_t k) {
    return has_errors[k] && pr[k].ell_err > 0 && std::isfinite(pr[k].ell_err);
  });
  auto nu_at = [&](double mu_c, double alpha) {
    std::vector<double> Y, ell, err;
    for (std::size_t k : nu_set) {
      Y.push_back(pr[k].mu / mu_c), ell.push_back(pr[k].fit.ell);
      if (nu_weighted) err.push_back(pr[k].ell_err);
    }
    return fit_nu(Y, ell, err, alpha);
  };
  if ((nu_set.empty() || (!nu_weighted && nu_set.size() < 2)) && options.allow_missing_nu) {
    // The caller has another estimator of nu (the non-local fit): report the gap, not an error.
    const double nan = std::numeric_limits<double>::quiet_NaN();
    res.nu = {nan, nan};
    res.nu_error_statistical = res.nu_error_propagated = nan;
    res.covariance.topLeftCorner<3, 3>() = fit.covariance;
    res.covariance.row(3).setConstant(nan), res.covariance.col(3).setConstant(nan);
    // all_flowing data (uniform shear) have no relaxation lengths by construction: not a warning.
    if (!options.all_flowing)
      res.warnings.push_back(fmt::format("no linear estimate of nu: {} profiles usable for l(Y_b) (linear regime, "
                                         "non-degenerate, Y_b != 1)", nu_set.size()));
    return res;
  }
  if (nu_set.empty() || (!nu_weighted && nu_set.size() < 2))
    throw InputError(fmt::format("{} profiles usable for nu (linear regime, non-degenerate, Y_b != 1): need at least "
                                 "{}{}; --mu-only fits mu(I) alone",
                                 nu_set.size(), nu_weighted ? 1 : 2,
                                 options.include_degenerate ? "" : " (--include-degenerate uses flagged fits too)"));
  res.nu_fit = nu_at(law.mu_c, law.alpha);
  if (!res.nu_fit.converged) throw NumericalError("nu fit did not converge: " + res.nu_fit.message);
  for (std::size_t k : nu_set) pr[k].in_nu_fit = true;
  // The divergence check, on the lengths used for nu and on every resolved length (the
  // "nonlinear" flag included: a length set partly by the buffers still diverges if the bulk does).
  std::vector<std::size_t> resolved_set;
  for (std::size_t k = 0; k < pr.size(); ++k)
    if (pr[k].fit.converged && !pr[k].degenerate && std::fabs(pr[k].Y_b - 1) >= kAtYield && pr[k].ell_err > 0 &&
        std::isfinite(pr[k].ell_err))
      resolved_set.push_back(k);
  for (int side = 0; side < 4; ++side) {
    std::vector<double> Y, ell, err;
    const bool all = side >= 2;
    for (std::size_t k : all ? resolved_set : nu_set) {
      const double y = pr[k].mu / law.mu_c;
      const bool below = side % 2 == 0;
      if (below != (y < 1)) continue;
      // Above yield l_> sqrt(alpha/Y) is the pure power of (Y - 1) (l_> itself carries sqrt(Y)).
      const double reduce = below ? 1.0 : std::sqrt(law.alpha / y);
      Y.push_back(y), ell.push_back(pr[k].fit.ell * reduce);
      if (all || nu_weighted) err.push_back(pr[k].ell_err * reduce);
    }
    DivergenceFit* out[4] = {&res.divergence_below, &res.divergence_above, &res.divergence_below_resolved,
                             &res.divergence_above_resolved};
    *out[side] = fit_divergence(Y, ell, err);
  }

  // Propagation of the (mu_c, b, alpha) covariance into nu (b does not enter l(Y_b)).
  Eigen::RowVector3d J = Eigen::RowVector3d::Zero();
  {
    const double h = 1e-6 * law.mu_c;
    J(0) = (nu_at(law.mu_c + h, law.alpha).nu.value - nu_at(law.mu_c - h, law.alpha).nu.value) / (2 * h);
    if (!options.fixed_alpha) {
      const double ha = 1e-6 * law.alpha;
      J(2) = (nu_at(law.mu_c, law.alpha + ha).nu.value - nu_at(law.mu_c, law.alpha - ha).nu.value) / (2 * ha);
    }
  }
  const Eigen::Matrix3d& C = fit.covariance;
  const double var_prop = (J * C * J.transpose())(0, 0);
  res.nu_error_statistical = res.nu_fit.nu.error;
  res.nu_error_propagated = std::sqrt(std::max(0.0, var_prop));
  res.nu = {res.nu_fit.nu.value, std::hypot(res.nu_error_statistical, res.nu_error_propagated)};
  res.covariance.topLeftCorner<3, 3>() = C;
  const Eigen::RowVector3d cross = J * C;
  res.covariance.block<1, 3>(3, 0) = cross;
  res.covariance.block<3, 1>(0, 3) = cross.transpose();
  res.covariance(3, 3) = res.nu.error * res.nu.error;
  return res;
}
}  // namespace

namespace {
nlohmann::json estimate(const ParamEstimate& e) { return {{"value", e.value}, {"error", e.error}}; }
}  // namespace

nlohmann::json campaign_json(const CampaignResult& r, const CampaignOptions& options) {
  nlohmann::json j;
  j["program"] = {{"name", "nlrheo calibrate"}, {"version", kVersion}, {"git_revision", kGitRevision}};
  j["units"] = "d = rho = 1 (or the metadata's d, rho); mu, Y_b dimensionless; ell in d; gamma_dot in sqrt(P_b/rho)/d";
  j["model"] = "mu(I) = mu_c + b I^alpha; l_< = sqrt(nu/(1-Y_b)), l_> = sqrt(Y_b nu/(alpha (Y_b-1))) (Bouzid et al. 2013)";
  j["mu_c"] = estimate(r.mu_fit.mu_c);
  j["b"] = estimate(r.mu_fit.b);
  j["alpha"] = estimate(r.mu_fit.alpha);
  j["alpha"]["fixed"] = options.fixed_alpha.has_value();
  if (options.given_law)  // the law is data here, not a result
    for (const char* k : {"mu_c", "b", "alpha"}) j[k]["method"] = "given", j[k]["source"] = options.given_law_source;
  j["nu"] = estimate(r.nu);
  j["nu"]["method"] = "linear";
  j["nu_linear"] = {{"value", r.nu.value},
                    {"error", r.nu.error},
                    {"error_statistical", r.nu_error_statistical},
                    {"error_propagated_from_mu_fit", r.nu_error_propagated},
                    {"chi2", r.nu_fit.chi2},
                    {"dof", r.nu_fit.dof},
                    {"points_below", r.nu_fit.points_below},
                    {"points_above", r.nu_fit.points_above},
                    {"note", "fit of the sinh-fit lengths to l_<, l_> (linear response); flagged profiles excluded unless include_degenerate"}};
  auto divergence = [](const DivergenceFit& d) {
    const bool ok = d.points >= 2;
    return nlohmann::json{{"points", d.points},
                          {"exponent", ok ? nlohmann::json(d.exponent) : nlohmann::json()},
                          {"exponent_error", ok && d.points > 2 ? nlohmann::json(d.exponent_err) : nlohmann::json()},
                          {"prefactor", ok ? nlohmann::json(d.prefactor) : nlohmann::json()},
                          {"chi2", ok ? nlohmann::json(d.chi2) : nlohmann::json()}};
  };
  j["divergence"] = {{"below", divergence(r.divergence_below)},
                     {"above", divergence(r.divergence_above)},
                     {"below_all_resolved", divergence(r.divergence_below_resolved)},
                     {"above_all_resolved", divergence(r.divergence_above_resolved)},
                     {"expected_exponent", -0.5},
                     {"note", "l ~ |Y_b - 1|^exponent, weighted line in log-log through the points used for nu_linear on each side (*_all_resolved: every converged, non-degenerate length, the nonlinear flag ignored); above yield l sqrt(alpha/Y_b), the pure power in l_>"}};
  nlohmann::json m = nlohmann::json::array();
  for (int a = 0; a < 4; ++a) {
    nlohmann::json row = nlohmann::json::array();
    for (int b = 0; b < 4; ++b) row.push_back(r.covariance(a, b));
    m.push_back(row);
  }
  j["covariance"] = {{"parameters", {"mu_c", "b", "alpha", "nu"}}, {"matrix", m}};
  std::size_t in_mu = 0;
  for (const auto& p : r.profiles) in_mu += p.in_mu_fit;
  j["mu_fit"] = {{"points", in_mu},
                 {"chi2", r.mu_fit.chi2},
                 {"dof", r.mu_fit.dof},
                 {"selection_rounds", r.selection_rounds},
                 {"correlation", {{"mu_c_b", r.mu_fit.correlation_mu_c_b}, {"mu_c_alpha", r.mu_fit.correlation_mu_c_alpha}, {"b_alpha", r.mu_fit.correlation_b_alpha}}},
                 {"condition_number", r.mu_fit.condition_number},
                 {"message", r.mu_fit.message},
                 {"selection", options.given_law ? "none: mu(I) given (" + options.given_law_source + ")"
                               : options.all_flowing
                                   ? "every usable profile (all_flowing)"
                                   : "grown from the n_free+1 points of highest mu, adding the next by mu while it lies above the current fit's mu_c"}};
  j["options"] = {{"alpha", options.fixed_alpha ? nlohmann::json(*options.fixed_alpha) : nlohmann::json("free")},
                  {"all_flowing", options.all_flowing},
                  {"include_degenerate", options.include_degenerate},
                  {"linear_window_max", options.linear_window_max}};
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& p : r.profiles) {
    const auto& f = p.fit;
    rows.push_back({{"source", p.source},
                    {"tau", p.tau},
                    {"P_b", p.P_b},
                    {"H", p.H},
                    {"Delta", p.Delta},
                    {"mu", p.mu},
                    {"mu_err", p.mu_err},
                    {"Y_b", p.Y_b},
                    {"I", p.I},
                    {"I_err", p.I_err},
                    {"gamma_dot_inf", f.gamma_dot_inf},
                    {"gamma_dot_inf_err", p.gamma_dot_inf_err},
                    {"ell", f.ell},
                    {"ell_err", p.ell_err},
                    {"u_err_kind", p.u_err_kind},
                    {"fit_errors", {{"gamma_dot_inf_err", f.gamma_dot_inf_err}, {"ell_err", f.ell_err}}},
                    {"bootstrap",
                     {{"resamples", p.bootstrap.resamples},
                      {"converged", p.bootstrap.converged},
                      {"ell_err", p.bootstrap.ell_err},
                      {"gamma_dot_inf_err", p.bootstrap.gamma_dot_inf_err},
                      {"ell_p16", p.bootstrap.ell_p16},
                      {"ell_p84", p.bootstrap.ell_p84},
                      {"gamma_dot_inf_p16", p.bootstrap.gamma_dot_inf_p16},
                      {"gamma_dot_inf_p84", p.bootstrap.gamma_dot_inf_p84},
                      {"ell_sd", p.bootstrap.ell_sd},
                      {"gamma_dot_inf_sd", p.bootstrap.gamma_dot_inf_sd},
                      {"errors", "half the 16-84 percentile range"}}},
                    {"covariance_gd_ell", f.covariance},
                    {"correlation_gd_ell", f.correlation},
                    {"u_edge", f.u_edge},
                    {"u_center", f.u_center},
                    {"rms_residual", f.rms_residual},
                    {"chi2", f.chi2},
                    {"dof_effective", f.dof_effective},
                    {"points", f.points},
                    {"converged", f.converged},
                    {"message", f.message},
                    {"degenerate", p.degenerate},
                    {"edge_nonlinearity", f.edge_nonlinearity},
                    {"linear_window", p.linear_window},
                    {"nonlinear", p.nonlinear},
                    {"in_mu_fit", p.in_mu_fit},
                    {"in_nu_fit", p.in_nu_fit},
                    {"linear_bulk", p.linear_bulk},
                    {"flags", p.flags}});
  }
  j["profiles"] = rows;
  j["warnings"] = r.warnings;
  return j;
}

std::string rheology_toml(const CampaignResult& r) {
  return fmt::format(
      "# nlrheo calibrate {} ({}): paste into a scene, or pass each key with --set rheology.KEY=VALUE\n"
      "# errors (1 sigma): mu_c {:.3g}, b {:.3g}, alpha {:.3g}, nu {:.3g} (nu from l_<, l_>: linear response)\n"
      "[rheology]\nlaw = \"power\"\nmu_c = {:.17g}\nb = {:.17g}\nalpha = {:.17g}\nnu = {:.17g}\n",
      kVersion, kGitRevision, r.mu_fit.mu_c.error, r.mu_fit.b.error, r.mu_fit.alpha.error, r.nu.error,
      r.mu_fit.mu_c.value, r.mu_fit.b.value, r.mu_fit.alpha.value, r.nu.value);
}

std::string rheology_toml(const nlohmann::json& c) {
  auto value = [&](const char* k) { return c.at(k).at("value").get<double>(); };
  auto error = [&](const char* k) { return c.at(k).at("error").get<double>(); };
  auto method = [&](const char* k) {
    return c.at(k).contains("method") ? c.at(k).at("method").get<std::string>() : std::string("local mu(I) fit");
  };
  return fmt::format(
      "# nlrheo calibrate {} ({}): paste into a scene, or pass each key with --set rheology.KEY=VALUE\n"
      "# errors (1 sigma): mu_c {:.3g}, b {:.3g}, alpha {:.3g}, nu {:.3g}\n"
      "# methods: mu_c, b, alpha: {}; nu: {}\n"
      "[rheology]\nlaw = \"power\"\nmu_c = {:.17g}\nb = {:.17g}\nalpha = {:.17g}\nnu = {:.17g}\n",
      kVersion, kGitRevision, error("mu_c"), error("b"), error("alpha"), error("nu"), method("mu_c"), method("nu"),
      value("mu_c"), value("b"), value("alpha"), value("nu"));
}

}  // namespace nlrheo::calibration
