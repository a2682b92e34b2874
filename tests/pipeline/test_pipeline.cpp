// `nlrheo pipeline` (issue 6): campaign files are validated like scenes, a campaign runs end to
// end, completed runs are reused, a changed scene is refused without touching the old run, and
// a run interrupted inside a campaign resumes to the same profiles, bit for bit.
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "nlrheo/core/error.hpp"
#include "nlrheo/dem/job.hpp"
#include "nlrheo/pipeline/pipeline.hpp"

namespace fs = std::filesystem;
using namespace nlrheo;
using namespace nlrheo::pipeline;

namespace {

const std::string kTiny = std::string(NLRHEO_SOURCE_DIR) + "/data/scenes/dem_tiny.toml";

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("nlrheo_test_pipeline_" + name);
  fs::remove_all(d);
  return d;
}

std::string read(const fs::path& p) {
  std::ifstream f(p);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

std::string error_of(const std::string& text) {
  try {
    (void)read_campaign_text(text, "c.toml", NLRHEO_SOURCE_DIR);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

// A study group of two very short tiny-cell runs (no calibration: seconds, no solver).
std::string tiny_study(const std::string& extra_run_set = "") {
  return "[campaign]\ntitle = \"tiny\"\nset = [\"run.t_transient=2\", \"run.t_average=2\", "
         "\"measure.blocks=2\", "
         "\"run.checkpoint_every=0\"]\n"
         "[[group]]\nname = \"study\"\nscene = \"" +
         kTiny +
         "\"\ncalibrate = false\n"
         "runs = [ { name = \"kn1e3\", set = [\"dem.kn_over_P=1e3\"" +
         extra_run_set +
         "] },"
         " { name = \"kn1e4\", set = [\"dem.kn_over_P=1e4\"] } ]\n";
}

// The tiny study campaign into `out`, two jobs, no plots.
PipelineOptions tiny_study_options(const fs::path& out) {
  PipelineOptions o;
  o.campaign = read_campaign_text(tiny_study(), "c.toml", ".");
  o.out = out;
  o.plot = false;
  o.jobs = 2;
  return o;
}

}  // namespace

TEST(CampaignFile, OverridesMergeCampaignGroupRunLaterWins) {
  const Campaign c = read_campaign_text(
      "[campaign]\nset = [\"run.t_average=5\", \"dem.N=100\"]\n"
      "[[group]]\nname = \"g\"\nscene = \"" +
          kTiny +
          "\"\nset = [\"dem.N=120\", \"buffer.g=0.1\"]\n"
          "runs = [ { name = \"a\", set = [\"buffer.g=0.2\"] } ]\n",
      "c.toml", ".");
  ASSERT_EQ(c.groups.size(), 1u);
  const auto& o = c.groups[0].runs[0].overrides;
  ASSERT_EQ(o.size(), 3u);
  EXPECT_EQ(o[0], "run.t_average=5");
  EXPECT_EQ(o[1], "dem.N=120");
  EXPECT_EQ(o[2], "buffer.g=0.2");
  EXPECT_TRUE(c.groups[0].calibrate);
}

TEST(CampaignFile, ErrorsNameFileLineKeyAndRule) {
  const std::string base = "[[group]]\nname = \"g\"\nscene = \"" + kTiny + "\"\n";
  std::string e = error_of(base + "calibrat = true\nruns = [ { name = \"a\" } ]\n");
  EXPECT_NE(e.find("c.toml:4"), std::string::npos) << e;
  EXPECT_NE(e.find("group.g.calibrat"), std::string::npos) << e;
  EXPECT_NE(e.find("did you mean 'group.g.calibrate'"), std::string::npos) << e;

  e = error_of(base + "runs = [ { name = \"a/b\" } ]\n");
  EXPECT_NE(e.find("'a/b' must be a folder name"), std::string::npos) << e;
  e = error_of(base + "runs = [ { name = \"a\" }, { name = \"a\" } ]\n");
  EXPECT_NE(e.find("used twice"), std::string::npos) << e;
  e = error_of(base + "runs = [ { name = \"a\", set = [\"N=5\"] } ]\n");
  EXPECT_NE(e.find("section.key=value"), std::string::npos) << e;
  e = error_of(base + "alpha = -1\nruns = [ { name = \"a\" } ]\n");
  EXPECT_NE(e.find("group.g.alpha"), std::string::npos) << e;
  EXPECT_NE(e.find("must be > 0"), std::string::npos) << e;
  e = error_of(base + "window_scan = [1, -2]\nruns = [ { name = \"a\" } ]\n");
  EXPECT_NE(e.find("group.g.window_scan"), std::string::npos) << e;
  e = error_of(base + "creep_mu_c_scan = [0.25, -0.1]\nruns = [ { name = \"a\" } ]\n");
  EXPECT_NE(e.find("group.g.creep_mu_c_scan: entry -0.1: must be > 0"), std::string::npos) << e;
  e = error_of(base + "creep_mu_c_scan = 0.25\nruns = [ { name = \"a\" } ]\n");
  EXPECT_NE(e.find("group.g.creep_mu_c_scan"), std::string::npos) << e;
  e = error_of(base + "nonlinear_fit = \"some\"\nruns = [ { name = \"a\" } ]\n");
  EXPECT_NE(e.find("group.g.nonlinear_fit"), std::string::npos) << e;
  e = error_of(base + "runs = []\n");
  EXPECT_NE(e.find("group.g.runs"), std::string::npos) << e;
  e = error_of("[[group]]\nname = \"g\"\nscene = \"no/such/scene.toml\"\nruns = [ { name = \"a\" } ]\n");
  EXPECT_NE(e.find("no such scene file"), std::string::npos) << e;
  e = error_of("[[group]]\nname = \"g\"\nscene = \"embedded:nope\"\nruns = [ { name = \"a\" } ]\n");
  EXPECT_NE(e.find("no scene of that name"), std::string::npos) << e;
  e = error_of("[campaign]\ntitle = 3\n[[group]]\nname = \"g\"\nscene = \"" + kTiny +
               "\"\nruns = [ { name = \"a\" } ]\n");
  EXPECT_NE(e.find("campaign.title"), std::string::npos) << e;
  e = error_of("[campaign]\ntitle = \"x\"\n");
  EXPECT_NE(e.find("at least one [[group]]"), std::string::npos) << e;
}

TEST(CampaignFile, MuOnlyGroupLendsItsLawToALaterGroup) {
  const std::string group = "[[group]]\nscene = \"" + kTiny + "\"\nruns = [ { name = \"a\" } ]\n";
  const Campaign c = read_campaign_text(
      "[[group]]\nname = \"u\"\ncalibrate = \"mu_only\"\n" + group.substr(10) +
          "[[group]]\nname = \"b\"\nrheology_from = \"u\"\nnote = \"why\"\n" + group.substr(10),
      "c.toml", fs::current_path());
  ASSERT_EQ(c.groups.size(), 2u);
  EXPECT_TRUE(c.groups[0].calibrate);
  EXPECT_TRUE(c.groups[0].mu_only);
  EXPECT_EQ(c.groups[1].rheology_from, "u");
  EXPECT_FALSE(c.groups[1].nonlinear_fit_all);  // nu only: the law is given
  EXPECT_EQ(c.groups[1].note, "why");

  auto two = [&](const std::string& first, const std::string& second) {
    return error_of("[[group]]\nname = \"u\"\n" + first + group.substr(10) + "[[group]]\nname = \"b\"\n" +
                    second + group.substr(10));
  };
  std::string e = two("", "rheology_from = \"x\"\n");
  EXPECT_NE(e.find("group.b.rheology_from"), std::string::npos) << e;
  EXPECT_NE(e.find("defined earlier"), std::string::npos) << e;
  e = two("calibrate = false\n", "rheology_from = \"u\"\n");
  EXPECT_NE(e.find("not calibrated"), std::string::npos) << e;
  e = two("", "calibrate = \"mu_only\"\nrheology_from = \"u\"\n");
  EXPECT_NE(e.find("needs calibrate = true"), std::string::npos) << e;
  e = two("", "rheology_from = \"u\"\nalpha = 1\n");
  EXPECT_NE(e.find("group.b.alpha"), std::string::npos) << e;
  e = two("", "rheology_from = \"u\"\nnonlinear_fit = \"all\"\n");
  EXPECT_NE(e.find("group.b.nonlinear_fit"), std::string::npos) << e;
  e = two("calibrate = \"mu\"\n", "");
  EXPECT_NE(e.find("group.u.calibrate"), std::string::npos) << e;
  EXPECT_NE(e.find("\"mu_only\""), std::string::npos) << e;
}

TEST(CampaignFile, EmbeddedDefaultAndPaperCampaignsParse) {
  const Campaign d = default_campaign();
  ASSERT_EQ(d.groups.size(), 2u);
  EXPECT_TRUE(d.groups[0].mu_only);  // mu(I) from uniform shear
  EXPECT_GE(d.groups[0].runs.size(), 6u);
  EXPECT_EQ(d.groups[1].rheology_from, d.groups[0].name);  // nu from the buffered cell
  EXPECT_GE(d.groups[1].runs.size(), 4u);
  EXPECT_TRUE(d.groups[1].paper.has_value());
  const Campaign p = read_campaign_file(std::string(NLRHEO_SOURCE_DIR) + "/data/campaigns/paper.toml");
  EXPECT_EQ(p.groups.size(), 3u);  // frictional, frictionless, rigidity_frictional
  EXPECT_GE(p.run_count(), 27u);
}

TEST(Pipeline, BadOverrideInAnyRunIsRefusedBeforeAnythingIsWritten) {
  const fs::path out = fresh_dir("bad");
  PipelineOptions o;
  o.campaign = read_campaign_text(tiny_study(", \"dem.e=1.5\""), "c.toml", ".");
  o.out = out;
  o.plot = false;
  try {
    (void)run_pipeline(o);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("study"), std::string::npos) << m;
    EXPECT_NE(m.find("kn1e3"), std::string::npos) << m;
    EXPECT_NE(m.find("dem.e"), std::string::npos) << m;
  }
  EXPECT_FALSE(fs::exists(out));
}

TEST(Pipeline, StudyCampaignRunsReusesAndRefusesAChangedScene) {
  const fs::path out = fresh_dir("study");
  const PipelineOptions o = tiny_study_options(out);
  const PipelineResult r = run_pipeline(o);
  ASSERT_TRUE(r.completed);
  EXPECT_EQ(r.runs_total, 2);
  EXPECT_EQ(r.runs_done, 2);
  EXPECT_EQ(r.runs_reused, 0);
  for (const char* f : {"report.md", "pipeline.json", "campaign.toml", "study/scene.toml",
                        "study/kn1e3/run.json", "study/kn1e4/profiles.csv"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  const auto rows = r.summary.at("groups").at(0).at("study");
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows.at(0).at("kn_over_P").get<double>(), 1e3);
  EXPECT_GT(rows.at(0).at("mu").get<double>(), 0.05);  // a sheared frictional packing
  EXPECT_LT(rows.at(0).at("mu").get<double>(), 1.0);
  // Stiffer contacts: shorter contact time, smaller dt (dt ~ k_n^-1/2), more steps.
  EXPECT_NEAR(rows.at(0).at("dt").get<double>() / rows.at(1).at("dt").get<double>(), std::sqrt(10.0), 1e-6);
  EXPECT_NE(read(out / "report.md").find("| kn1e3 | 1000 |"), std::string::npos);

  const std::string run_json = read(out / "study/kn1e3/run.json");
  const PipelineResult again = run_pipeline(o);
  EXPECT_TRUE(again.completed);
  EXPECT_EQ(again.runs_reused, 2);
  EXPECT_EQ(again.runs_done, 0);
  EXPECT_EQ(read(out / "study/kn1e3/run.json"), run_json);

  PipelineOptions changed = o;
  changed.campaign = read_campaign_text(tiny_study(", \"walls.U_w=0.3\""), "c.toml", ".");
  try {
    (void)run_pipeline(changed);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("walls.U_w"), std::string::npos) << e.what();
  }
  EXPECT_EQ(read(out / "study/kn1e3/run.json"), run_json);
}

// A run made before dem.damp_t existed has no such key in its run.json: it ran without a
// tangential dashpot, which is damp_t = 0, the default, so it is reused (the committed paper
// campaign's runs are such runs). Any other value is another scene and is refused.
TEST(Pipeline, RunWithoutAKeyAddedLaterIsReusedAsItsDefault) {
  const fs::path out = fresh_dir("added_later");
  const PipelineOptions o = tiny_study_options(out);
  ASSERT_TRUE(run_pipeline(o).completed);
  const fs::path run_json = out / "study/kn1e3/run.json";
  auto rewrite = [&](auto&& edit) {
    nlohmann::json j = nlohmann::json::parse(read(run_json));
    edit(j.at("scene").at("dem"));
    std::ofstream(run_json) << j.dump(2);
  };
  ASSERT_EQ(nlohmann::json::parse(read(run_json)).at("scene").at("dem").at("damp_t").get<double>(), 0.0);
  rewrite([](nlohmann::json& dem) { dem.erase("damp_t"); });
  const PipelineResult again = run_pipeline(o);
  EXPECT_TRUE(again.completed);
  EXPECT_EQ(again.runs_reused, 2);
  EXPECT_EQ(again.runs_done, 0);

  rewrite([](nlohmann::json& dem) { dem["damp_t"] = 0.5; });
  try {
    (void)run_pipeline(o);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("dem.damp_t: 0.5 -> 0.0"), std::string::npos) << e.what();
  }
}

TEST(Pipeline, InterruptedRunResumesToTheUninterruptedProfiles) {
  const fs::path a = fresh_dir("resume_a"), b = fresh_dir("resume_b");
  PipelineOptions o;
  o.campaign = read_campaign_text(tiny_study(), "c.toml", ".");
  o.plot = false;
  o.jobs = 1;
  o.out = a;
  ASSERT_TRUE(run_pipeline(o).completed);

  // The same first run, interrupted part way by the job's test hook, then the pipeline.
  dem::DemJobOptions j;
  j.scene = kTiny;
  j.overrides = o.campaign.groups[0].runs[0].overrides;
  j.output = b / "study" / "kn1e3";
  j.plot = false;
  j.progress = false;
  j.interrupt_at_step = 3000;
  ASSERT_FALSE(dem::run_dem_job(j).completed);
  ASSERT_TRUE(fs::exists(b / "study/kn1e3/checkpoint.bin"));
  o.out = b;
  const PipelineResult r = run_pipeline(o);
  ASSERT_TRUE(r.completed);
  const auto ja = nlohmann::json::parse(read(a / "study/kn1e3/run.json"));
  const auto jb = nlohmann::json::parse(read(b / "study/kn1e3/run.json"));
  EXPECT_EQ(jb.at("steps").at("resumed_from").get<long>(), 3000);
  EXPECT_EQ(ja.at("steps").at("done"), jb.at("steps").at("done"));
  EXPECT_EQ(read(a / "study/kn1e3/profiles.csv"), read(b / "study/kn1e3/profiles.csv"));
}
