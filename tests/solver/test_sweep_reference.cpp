// The issue-19 sweep against its stored sweep.csv (tests/solver/data/README.md): the per-row
// analysis was made cheaper without changing what it reports, so every field must print
// identically (17 significant digits). The opt-in variants are checked against the same file:
// --no-fit leaves the fit columns blank and the rest unchanged; a warm-started fit reaches the
// same minimum to the fit's stopping rule.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "nlrheo/solvers/sweep.hpp"
#include "test_helpers.hpp"

namespace nlrheo {
namespace {

using Table = std::vector<std::vector<std::string>>;

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in) << path;
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

Table parse_csv(const std::string& text) {
  Table t;
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);) {
    std::vector<std::string> fields;
    std::string field;
    std::istringstream fs(line);
    while (std::getline(fs, field, ',')) fields.push_back(field);
    if (!line.empty() && line.back() == ',') fields.emplace_back();
    t.push_back(fields);
  }
  return t;
}

// The CLI's sweep: the shipped scene with --set cell.P_w=0.25 --set grid.n=N, values as
// `--from 0.5 --to 2 --steps 301` makes them.
SweepResult issue_sweep(int n, const SweepOptions& options) {
  const std::string text =
      read_text(std::string(NLRHEO_SOURCE_DIR) + "/data/scenes/shear_cell_frictional.toml");
  std::vector<double> values;
  for (int k = 0; k < 301; ++k) values.push_back(0.5 + (2.0 - 0.5) * (static_cast<double>(k) / 300));
  auto scene_at = [&](double v) {
    ParamReader r = ParamReader::from_string(text, "shear_cell_frictional.toml");
    r.apply_override("cell.P_w=0.25");
    r.apply_override(fmt::format("grid.n={}", n));
    r.apply_override(fmt::format("cell.Y_b={:.17g}", v));
    Scene s = read_scene(r);
    r.finish();
    return s;
  };
  return run_sweep("cell.Y_b", values, scene_at, options);
}

Table stored(int n) {
  return parse_csv(
      read_text(fmt::format("{}/tests/solver/data/sweep_paper_cell_Pw0.25_n{}.csv", NLRHEO_SOURCE_DIR, n)));
}

bool is_fit_column(const std::string& name) {
  for (const char* c : {"ell_fit", "ell_fit_err", "gamma_dot_inf", "gamma_dot_inf_err", "cov_gd_ell",
                        "corr_gd_ell", "fit_degenerate"})
    if (name == c) return true;
  return false;
}

// Compares field by field; fit columns go through `fit_field(stored, got, column)`. Columns added
// after the stored file was made (flux) follow the stored ones and are not compared here.
template <class FitField>
void compare(const Table& want, const Table& got, FitField fit_field) {
  ASSERT_EQ(want.size(), got.size());
  ASSERT_GE(got[0].size(), want[0].size());
  ASSERT_EQ(want[0], std::vector<std::string>(got[0].begin(), got[0].begin() + want[0].size()));  // header
  for (std::size_t i = 1; i < want.size(); ++i) {
    ASSERT_EQ(got[0].size(), got[i].size()) << "row " << i;
    for (std::size_t j = 0; j < want[i].size(); ++j) {
      if (is_fit_column(want[0][j])) fit_field(want[i][j], got[i][j], want[0][j], i);
      else EXPECT_EQ(want[i][j], got[i][j]) << "row " << i << ", column " << want[0][j];
    }
  }
}

void expect_identical(int n) {
  const Table got = parse_csv(sweep_csv(issue_sweep(n, {})));
  compare(stored(n), got,
          [](const std::string& a, const std::string& b, const std::string& col, std::size_t i) {
            EXPECT_EQ(a, b) << "row " << i << ", column " << col;
          });
}

TEST(SweepReference, PaperCellN201PrintsEveryFieldAsStored) { expect_identical(201); }
TEST(SweepReference, PaperCellN2201PrintsEveryFieldAsStored) { expect_identical(2201); }

TEST(SweepReference, NoFitBlanksOnlyTheFitColumns) {
  SweepOptions o;
  o.analysis = SweepAnalysis::NoFit;
  const Table got = parse_csv(sweep_csv(issue_sweep(201, o)));
  compare(stored(201), got,
          [](const std::string&, const std::string& b, const std::string& col, std::size_t i) {
            EXPECT_TRUE(b.empty() || (col == "fit_degenerate" && b == "0"))
                << "row " << i << ", column " << col << ": " << b;
          });
}

// Levenberg-Marquardt from the previous row's ln(ell) ends at the same minimum; its stall rule
// accepts it at ~1e-8 relative here (measured: 3e-8 at most, on cov_gd_ell), far inside the
// fit's own statistical error (ell_fit_err / ell_fit ~ 1e-3).
TEST(SweepReference, WarmStartedFitReachesTheSameMinimum) {
  SweepOptions o;
  o.warm_fit = true;
  const Table got = parse_csv(sweep_csv(issue_sweep(201, o)));
  double worst = 0;
  compare(stored(201), got,
          [&](const std::string& a, const std::string& b, const std::string& col, std::size_t i) {
            if (col == "fit_degenerate" || a.empty() || b.empty()) {
              EXPECT_EQ(a, b) << "row " << i << ", column " << col;
              return;
            }
            const double x = std::stod(a), y = std::stod(b);
            worst = std::max(worst, std::fabs(x - y) / std::fabs(x));
            EXPECT_NEAR(y, x, 1e-6 * std::fabs(x)) << "row " << i << ", column " << col;
          });
  EXPECT_GT(worst, 0.0) << "the warm start changed nothing: is it still used?";
}

}  // namespace
}  // namespace nlrheo
