// The scene reader: typos never silently switch physics off; every message names key, value, rule.
#include <tuple>

#include <gtest/gtest.h>

#include "nlrheo/core/error.hpp"
#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/scene/scene.hpp"

namespace nlrheo {
namespace {

std::string error_of(const std::string& toml, const std::vector<std::string>& sets = {}) {
  try {
    ParamReader p = ParamReader::from_string(toml, "scene.toml");
    for (const auto& s : sets) p.apply_override(s);
    read_scene(p);
    p.finish();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

const std::string kGood = "[rheology]\nmu_c=0.267\nb=1.148\nalpha=1.0\nnu=8.08\n[cell]\nY_b=0.9\nP_w=0.6\n";

TEST(ParamReader, GoodSceneHasNoError) { EXPECT_EQ(error_of(kGood), ""); }

TEST(ParamReader, MisspeltKeyNamesFileLineAndNearestKey) {
  const auto e = error_of(kGood + "[grid]\nnn=100\n");
  EXPECT_NE(e.find("scene.toml:10"), std::string::npos) << e;
  EXPECT_NE(e.find("grid.nn"), std::string::npos) << e;
  EXPECT_NE(e.find("did you mean 'grid.n'"), std::string::npos) << e;
}

// An override is not a place: its unknown key is said first, its origin in brackets (issue 28:
// "--set: unknown key" read as if --set were the unknown thing), and --param is named as such.
TEST(ParamReader, MisspeltOverrideStartsWithTheProblemAndNamesItsOrigin) {
  const auto e = error_of(kGood, {"cell.Yb=0.8"});
  EXPECT_EQ(e.rfind("unknown key 'cell.Yb' (given by --set", 0), 0u) << e;
  EXPECT_NE(e.find("did you mean 'cell.Y_b'"), std::string::npos) << e;
  ParamReader p = ParamReader::from_string(kGood, "scene.toml");
  p.apply_override("cell.Yb=0.8", "--param");
  read_scene(p);
  try {
    p.finish();
    ADD_FAILURE() << "cell.Yb accepted";
  } catch (const InputError& x) {
    EXPECT_EQ(std::string(x.what()).rfind("unknown key 'cell.Yb' (given by --param", 0), 0u) << x.what();
  }
  EXPECT_EQ(p.where("cell.Yb"), "--param");
}

TEST(ParamReader, RuleViolationsNameKeyValueAndRule) {
  EXPECT_NE(error_of("[rheology]\nmu_c=0.267\nb=1.148\nalpha=-1\nnu=8\n[cell]\nY_b=0.9\nP_w=0.6\n")
                .find("rheology.alpha = -1: must be > 0"),
            std::string::npos);
  EXPECT_NE(error_of(kGood, {"rheology.nu=-2"}).find("rheology.nu = -2: must be >= 0 (--set)"),
            std::string::npos);
  EXPECT_NE(error_of(kGood, {"cell.P_w=1.5"}).find("cell.P_w = 1.5: must be <= cell.P_b"), std::string::npos);
  EXPECT_NE(error_of(kGood, {"grid.n=2"}).find("grid.n = 2: must be >= 3"), std::string::npos);
  EXPECT_NE(error_of(kGood, {"cell.Y_b=nan"}).find("cell.Y_b = nan: must be finite"), std::string::npos);
  EXPECT_NE(error_of(kGood, {"cell.H=\"wide\""}).find("cell.H = \"wide\": must be a number, got a string"),
            std::string::npos);
  EXPECT_NE(error_of(kGood, {"solver.scheme=fourth"}).find("must be one of \"compact4\", \"second_order\""),
            std::string::npos);
}

TEST(ParamReader, MissingRequiredKey) {
  EXPECT_NE(error_of("[rheology]\nmu_c=0.267\nb=1.148\nalpha=1\n[cell]\nY_b=0.9\nP_w=0.6\n")
                .find("rheology.nu = (missing): required key is missing"),
            std::string::npos);
}

TEST(ParamReader, LocalWallBelowYieldIsRefused) {
  // P_w = P_b: Y at the wall is Y_b < 1, so I_loc = 0 and the "local" condition cannot hold.
  const auto e = error_of(kGood, {"cell.P_w=1"});
  EXPECT_NE(e.find("boundary.bottom.type"), std::string::npos) << e;
  EXPECT_NE(e.find("needs Y > 1 at the wall"), std::string::npos) << e;
}

TEST(ParamReader, OverrideSetsAndCreatesKeys) {
  ParamReader p = ParamReader::from_string(kGood, "scene.toml");
  p.apply_override("grid.n=77");
  p.apply_override("solver.scheme = second_order");  // a bare word is a string
  const Scene s = read_scene(p);
  p.finish();
  EXPECT_EQ(s.n, 77);
  EXPECT_EQ(s.solver.scheme, Scheme::SecondOrder);
  EXPECT_EQ(p.resolved()["grid"]["n"], 77);
  EXPECT_EQ(p.resolved()["cell"]["H"], 45.0);  // defaults are echoed too
  EXPECT_EQ(p.where("grid.n"), "--set");
}

TEST(ParamReader, SyntaxErrorAndMissingFile) {
  EXPECT_THROW(ParamReader::from_string("[cell\nH=1", "x.toml"), InputError);
  EXPECT_THROW(ParamReader::from_file("/nonexistent/scene.toml"), InputError);
}

TEST(EditDistance, Basics) {
  EXPECT_EQ(edit_distance("grid.n", "grid.n"), 0u);
  EXPECT_EQ(edit_distance("cell.Yb", "cell.Y_b"), 1u);
  EXPECT_EQ(edit_distance("", "abc"), 3u);
}

}  // namespace
}  // namespace nlrheo

namespace nlrheo {
namespace {

// Issue 16: magnitudes no physical scene has are refused with the key, the value and the rule.
TEST(ParamReader, SubnormalNumbersAreRefusedForEveryKey) {
  for (const char* set :
       {"rheology.nu=1e-320", "rheology.b=1e-320", "cell.P_w=-1e-320", "solver.tolerance=4e-310"}) {
    const auto e = error_of(kGood, {set});
    const std::string key = std::string(set).substr(0, std::string(set).find('='));
    EXPECT_NE(e.find(key + " = "), std::string::npos) << e;
    EXPECT_NE(e.find("subnormal"), std::string::npos) << e;
  }
  EXPECT_EQ(error_of(kGood, {"cell.Delta=0"}), "");  // zero is no subnormal
}

TEST(ParamReader, PhysicalRangesNameTheBoundAndWhy) {
  const auto alpha = error_of(kGood, {"rheology.alpha=2.5e3"});
  EXPECT_NE(alpha.find("rheology.alpha = 2500.0: must be in [0.01, 10] (the exponent of mu(I)"),
            std::string::npos)
      << alpha;
  const auto H = error_of(kGood, {"cell.H=1e308"});
  EXPECT_NE(H.find("cell.H = "), std::string::npos) << H;
  EXPECT_NE(H.find("must be in [0, 1e+06] (grain diameters"), std::string::npos) << H;
  EXPECT_NE(error_of(kGood, {"rheology.nu=1e-9"}).find("rheology.nu = "), std::string::npos);
  // The sign rules keep their messages; nu = 0 (the local rheology) is no small nu.
  EXPECT_NE(error_of(kGood, {"rheology.alpha=0"}).find("rheology.alpha = 0: must be > 0"), std::string::npos);
  EXPECT_EQ(error_of(kGood, {"rheology.nu=0"}), "");
  EXPECT_EQ(error_of(kGood, {"rheology.alpha=10", "cell.H=1e6", "grid.n=400001"}), "");
}

// The typed read names its key once: the sign rule first, then the range, each with its message;
// a default is recorded as the value used; a required key is required.
TEST(ParamReader, TypedReadChecksRuleThenRangeAndRecordsTheValue) {
  constexpr Range kSmall{0, 2, "a test range"};
  auto read = [&](const std::string& toml) {
    ParamReader p = ParamReader::from_string(toml, "t.toml");
    const double a = p.get("s.a", 1.5, rules::positive, kSmall);
    const double b = p.get("s.b", rules::non_negative, kSmall);
    const double c = p.get("s.c", kSmall);
    return std::tuple{a, b, c, p.resolved()};
  };
  auto message = [&](const std::string& toml) {
    try {
      (void)read(toml);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  const auto [a, b, c, resolved] = read("[s]\nb = 0\nc = 1\n");
  EXPECT_EQ(a, 1.5);
  EXPECT_EQ(b, 0.0);
  EXPECT_EQ(c, 1.0);
  EXPECT_EQ(resolved.at("s").at("a").get<double>(), 1.5);
  EXPECT_NE(message("[s]\nb = 0\nc = 5\n").find("s.c = 5: must be in [0, 2] (a test range)"),
            std::string::npos);
  EXPECT_NE(message("[s]\na = -3\nb = 0\nc = 1\n").find("s.a = -3: must be > 0"), std::string::npos);
  EXPECT_NE(message("[s]\na = 3\nb = 0\nc = 1\n").find("s.a = 3: must be in [0, 2]"), std::string::npos);
  EXPECT_NE(message("[s]\nb = -1\nc = 1\n").find("s.b = -1: must be >= 0"), std::string::npos);
  EXPECT_NE(message("[s]\nc = 1\n").find("s.b"), std::string::npos) << "s.b is required";
}

}  // namespace
}  // namespace nlrheo
