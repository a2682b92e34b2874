// The mu_c side-by-side table (calibration/mu_c_table.hpp; docs/nu_estimators.md#mu-c-table) on
// calibration.json and threshold_fit.json objects made here from known laws: every row's mu(I)
// at every data set's lowest I is that law's, with the error its covariance gives; a data set's
// lowest I is the lowest fitted point of any of its rows, not a point no law fitted; a threshold
// row is a lower bound resting on no I.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "nlrheo/calibration/mu_c_table.hpp"
#include "nlrheo/core/error.hpp"

namespace nlrheo::calibration {
namespace {

using nlohmann::json;

struct Law {
  double mu_c, b, alpha;
  bool alpha_fixed;
  double s_mu_c, s_b, s_alpha;  // standard errors; the covariance is diagonal
  double mu(double I) const { return mu_c + b * std::pow(I, alpha); }
  double error(double I) const {
    const double Ia = std::pow(I, alpha);
    return std::sqrt(s_mu_c * s_mu_c + Ia * Ia * s_b * s_b + std::pow(b * Ia * std::log(I) * s_alpha, 2));
  }
};

// A calibration.json as `nlrheo calibrate` writes it, with the keys the table reads: the law, its
// covariance (nu's row null, as with --mu-only), and profiles on the law, those at `fitted` I in
// the mu(I) fit and those at `left_out` I not.
json calibration(const Law& l, const std::vector<double>& fitted, const std::vector<double>& left_out) {
  const double sa = l.alpha_fixed ? 0.0 : l.s_alpha;
  json m = json::array(
      {json::array({l.s_mu_c * l.s_mu_c, 0.0, 0.0, nullptr}), json::array({0.0, l.s_b * l.s_b, 0.0, nullptr}),
       json::array({0.0, 0.0, sa * sa, nullptr}), json::array({nullptr, nullptr, nullptr, nullptr})});
  json profiles = json::array();
  int k = 0;
  for (bool in : {true, false})
    for (double I : in ? fitted : left_out)
      profiles.push_back({{"source", "run" + std::to_string(k++)},
                          {"I", I},
                          {"I_err", 0.05 * I},
                          {"mu", in ? l.mu(I) : 0.5 * l.mu_c},  // left out: a creeping run below yield
                          {"mu_err", 0.002},
                          {"in_mu_fit", in}});
  return {{"mu_c", {{"value", l.mu_c}, {"error", l.s_mu_c}}},
          {"b", {{"value", l.b}, {"error", l.s_b}}},
          {"alpha", {{"value", l.alpha}, {"error", sa}, {"fixed", l.alpha_fixed}}},
          {"nu", {{"value", nullptr}, {"error", nullptr}, {"method", "none (mu_only)"}}},
          {"covariance", {{"parameters", {"mu_c", "b", "alpha", "nu"}}, {"matrix", m}}},
          {"profiles", profiles}};
}

json threshold_fit(double mu_c, double error, const std::vector<double>& h) {
  json brackets = json::array();
  for (double x : h) brackets.push_back({{"h", x}, {"theta_stopped", 15.0}, {"theta_flowing", 16.0}});
  return {
      {"gradient", {{"mu_c", {{"value", mu_c}, {"error", error}}}, {"nu", {{"value", 4.6}, {"error", 1.4}}}}},
      {"brackets", brackets}};
}

const Law kFree{0.247, 1.24, 0.62, false, 0.003, 0.38, 0.12};
const Law kFixed{0.2474, 1.25, 1.0, true, 0.0016, 0.09, 0.0};
const Law kBuffered{0.278, 1.05, 1.0, true, 0.004, 0.07, 0.0};

std::vector<MuCSource> sources() {
  return {mu_c_source_from_calibration("A free", "A", calibration(kFree, {3e-3, 1e-2, 3e-2, 0.1}, {1e-4}),
                                       "a.json"),
          // the same runs, the lowest one left out of this fit
          mu_c_source_from_calibration("A alpha 1", "A", calibration(kFixed, {1e-2, 3e-2, 0.1}, {3e-3}),
                                       "a1.json"),
          mu_c_source_from_calibration("B alpha 1", "", calibration(kBuffered, {2.5e-3, 0.02, 0.09}, {}),
                                       "b.json"),
          mu_c_source_from_threshold("incline", threshold_fit(0.282, 0.0085, {7.5, 11.6, 27.4}), "t.json")};
}

TEST(MuCTable, EveryLawAtEveryDataSetsLowestI) {
  const MuCTable t = build_mu_c_table(sources());
  // Data sets: A (shared by two rows), B (named by its label), no set for the threshold fit.
  ASSERT_EQ(t.data_sets.size(), 2u);
  EXPECT_EQ(t.data_sets[0].name, "A");
  EXPECT_EQ(t.data_sets[1].name, "B alpha 1");
  ASSERT_TRUE(t.data_sets[0].lowest && t.data_sets[1].lowest);
  // The lowest fitted I: 3e-3 (not the creeping 1e-4 no fit used), 2.5e-3.
  EXPECT_DOUBLE_EQ(t.data_sets[0].lowest->I, 3e-3);
  EXPECT_DOUBLE_EQ(t.data_sets[0].lowest->mu, kFree.mu(3e-3));
  EXPECT_DOUBLE_EQ(t.data_sets[1].lowest->I, 2.5e-3);

  const Law* laws[] = {&kFree, &kFixed, &kBuffered};
  ASSERT_EQ(t.rows.size(), 4u);
  for (int r = 0; r < 3; ++r) {
    ASSERT_EQ(t.rows[r].at.size(), 2u);
    for (std::size_t d = 0; d < 2; ++d) {
      const double I = t.data_sets[d].lowest->I;
      EXPECT_NEAR(t.rows[r].at[d].mu.value, laws[r]->mu(I), 1e-14) << r << " " << d;
      EXPECT_NEAR(t.rows[r].at[d].mu.error, laws[r]->error(I), 1e-12) << r << " " << d;
      EXPECT_FALSE(t.rows[r].at[d].lower_bound);
    }
  }
  // I ranges are the rows' own fitted points; the lowest measured is the data set's.
  EXPECT_DOUBLE_EQ(t.rows[0].I_min, 3e-3);
  EXPECT_DOUBLE_EQ(t.rows[0].I_max, 0.1);
  EXPECT_DOUBLE_EQ(t.rows[1].I_min, 1e-2);
  ASSERT_TRUE(t.rows[1].lowest_measured);
  EXPECT_DOUBLE_EQ(t.rows[1].lowest_measured->I, 3e-3);
  EXPECT_DOUBLE_EQ(t.rows[2].lowest_measured->I, 2.5e-3);
  // The threshold row: mu_c bounds mu(I) from below at every I; no I range, no measured point.
  const MuCTableRow& th = t.rows[3];
  EXPECT_FALSE(std::isfinite(th.I_min));
  EXPECT_FALSE(th.lowest_measured);
  for (const MuAt& a : th.at) {
    EXPECT_TRUE(a.lower_bound);
    EXPECT_DOUBLE_EQ(a.mu.value, 0.282);
    EXPECT_DOUBLE_EQ(a.mu.error, 0.0085);
  }
  EXPECT_DOUBLE_EQ(th.source.h_min, 7.5);
  EXPECT_DOUBLE_EQ(th.source.h_max, 27.4);
  EXPECT_EQ(th.source.brackets, 3);
}

TEST(MuCTable, JsonCarriesTheDocumentedKeys) {
  const json j = mu_c_table_json(build_mu_c_table(sources()));
  ASSERT_EQ(j.at("rows").size(), 4u);
  ASSERT_EQ(j.at("data_sets").size(), 2u);
  for (const auto& r : j.at("rows"))
    for (const char* k : {"label", "data", "kind", "file", "mu_c", "b", "alpha", "fitted_points", "I_range",
                          "lowest_I_measured", "mu_at_lowest_I"})
      EXPECT_TRUE(r.contains(k)) << k << " in " << r.dump();
  const auto& a1 = j.at("rows")[1];
  EXPECT_EQ(a1.at("kind"), "mu_fit");
  EXPECT_TRUE(a1.at("alpha").at("fixed").get<bool>());
  EXPECT_EQ(a1.at("fitted_points"), 3);
  EXPECT_DOUBLE_EQ(a1.at("I_range")[0].get<double>(), 1e-2);
  EXPECT_DOUBLE_EQ(a1.at("lowest_I_measured").at("I").get<double>(), 3e-3);
  EXPECT_EQ(a1.at("mu_at_lowest_I")[0].at("bound"), "exact");
  EXPECT_DOUBLE_EQ(a1.at("mu_at_lowest_I")[1].at("value").get<double>(), kFixed.mu(2.5e-3));
  const auto& th = j.at("rows")[3];
  EXPECT_EQ(th.at("kind"), "threshold_fit");
  EXPECT_TRUE(th.at("I_range").is_null());
  EXPECT_TRUE(th.at("lowest_I_measured").is_null());
  EXPECT_EQ(th.at("h_range").at("brackets"), 3);
  EXPECT_EQ(th.at("mu_at_lowest_I")[0].at("bound"), "lower");
}

TEST(MuCTable, RefusesWhatItCannotTabulate) {
  json moved = calibration(kFree, {3e-3, 1e-2, 0.1}, {});
  moved["mu_c"]["method"] = "nonlinear";  // the whole-profile fit moved the law off its points
  EXPECT_THROW(mu_c_source_from_calibration("x", "", moved, "moved.json"), InputError);
  const json none = calibration(kFree, {}, {1e-3});
  try {
    mu_c_source_from_calibration("x", "", none, "none.json");
    FAIL() << "no fitted point accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("none.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("in_mu_fit"), std::string::npos) << e.what();
  }
  json no_mu_c = calibration(kFree, {1e-3, 1e-2, 0.1}, {});
  no_mu_c.erase("mu_c");
  try {
    mu_c_source_from_calibration("x", "", no_mu_c, "nomu.json");
    FAIL() << "a calibration without mu_c accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("nomu.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("mu_c"), std::string::npos) << e.what();
  }
  EXPECT_THROW(mu_c_source_from_threshold("t", json{{"ngf", json::object()}}, "t.json"), InputError);
  std::vector<MuCSource> twice = sources();
  twice[1].label = twice[0].label;
  EXPECT_THROW(build_mu_c_table(twice), InputError);
  EXPECT_THROW(build_mu_c_table({}), InputError);
}

}  // namespace
}  // namespace nlrheo::calibration
