// `nlrheo._core`: the DEM job and the calibration, as `nlrheo dem` and `nlrheo calibrate` run them.
#include <fstream>
#include <random>

#include <fmt/format.h>
#include <pybind11/functional.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include "bindings.hpp"
#include "nlrheo/calibration/profile_inputs.hpp"
#include "nlrheo/core/error.hpp"
#include "nlrheo/dem/job.hpp"
#include "nlrheo/estimators/calibration_run.hpp"
#include "nlrheo/rheology/friction_law.hpp"

namespace py = pybind11;
namespace fs = std::filesystem;

namespace nlrheo::python {

namespace {

// A scene given as text is written to a file of its own for the DEM job, which reads files (its
// run.json then names that file). Relative paths inside such a scene resolve against the
// current directory's temporary folder, so a dict scene should give init.lammps_data absolute.
fs::path scene_file(const SceneSource& s) {
  if (!s.path.empty()) return s.path;
  std::random_device rd;
  const fs::path dir = fs::temp_directory_path() / fmt::format("nlrheo_scene_{:x}", rd());
  fs::create_directories(dir);
  const fs::path p = dir / "scene.toml";
  std::ofstream(p) << s.text;
  return p;
}

std::string dem_run(const SceneSource* scene, const fs::path& out, bool resume, int threads, bool plot,
                    const std::function<void(std::uint64_t, std::uint64_t)>& progress,
                    std::uint64_t interrupt_at_step) {
  dem::DemJobOptions o;
  if (resume) {
    if (scene && !scene->overrides.empty())
      throw InputError("resume: the run continues its own scene; overrides are not allowed");
    o.resume = out;
  } else {
    if (!scene) throw InputError("scene: required unless resume = True");
    o.scene = scene_file(*scene);
    o.overrides = scene->overrides;
    o.output = out;
  }
  if (threads < 1) throw InputError(fmt::format("threads = {}: must be >= 1", threads));
  o.threads = threads;
  o.progress = false;
  o.plot = plot;
  o.interrupt_at_step = interrupt_at_step;  // tests: as if SIGINT arrived there
  std::exception_ptr callback_error;
  if (progress)
    o.on_progress = [&](std::uint64_t done, std::uint64_t total) {
      py::gil_scoped_acquire locked;
      try {
        progress(done, total);
      } catch (...) {  // a failing callback must not unwind through the DEM's thread
        if (!callback_error) callback_error = std::current_exception();
      }
    };
  std::vector<std::string> warnings;  // the job's thread collects them; Python warns afterwards
  o.on_warning = [&warnings](const std::string& w) { warnings.push_back(w); };
  dem::DemJobResult r;
  {
    py::gil_scoped_release unlocked;
    r = dem::run_dem_job(o);
  }
  for (const auto& w : warnings)
    if (PyErr_WarnEx(PyExc_UserWarning, w.c_str(), 1) != 0) throw py::error_already_set();
  if (callback_error) std::rethrow_exception(callback_error);
  if (!r.completed)
    throw Error(
        fmt::format("interrupted by signal {} at step {}: checkpoint written; dem.run(out={}, resume=True) "
                    "continues",
                    r.signal, r.steps_done, out.string()));
  return r.summary.dump();
}

struct CalibrateArgs {
  std::vector<fs::path> inputs;
  std::optional<fs::path> out;
  std::optional<double> alpha;
  bool mu_only = false, all_flowing = false, include_degenerate = false, plot = false;
  std::optional<fs::path> rheology;
  double wall_exclusion = 1.0;
  std::optional<std::string> nonlinear_fit;  ///< none: all, or nu with a given law (as the command line)
  std::string nu_estimator = "auto";
};

// The keyword of calibrate() that sets each option, for CalibrationOptions::validate's messages.
std::string keyword(CalibrationKey key) {
  switch (key) {
    case CalibrationKey::Alpha: return "alpha";
    case CalibrationKey::WallExclusion: return "wall_exclusion";
    case CalibrationKey::GivenLaw: return "rheology";
    case CalibrationKey::MuOnly: return "mu_only";
    case CalibrationKey::NonlinearFit: return "nonlinear_fit";
    case CalibrationKey::NuEstimator: return "nu_estimator";
    default: return member_name(key);  // not a keyword here: its default cannot break a rule
  }
}

std::string calibrate(const CalibrateArgs& a) {
  CalibrationOptions o;
  const std::string nonlinear_fit = a.nonlinear_fit.value_or(a.rheology ? "nu" : "all");
  if (nonlinear_fit != "nu" && nonlinear_fit != "all")
    throw InputError(fmt::format("nonlinear_fit = {}: must be \"nu\" or \"all\"", nonlinear_fit));
  o.steps.fixed_alpha = a.alpha;
  o.mu_only = a.mu_only;
  o.nonlinear = !a.mu_only;
  o.bulk_creep = !a.mu_only;
  o.steps.all_flowing = a.all_flowing;
  o.steps.include_degenerate = a.include_degenerate;
  o.nonlinear_parameters = nonlinear_fit == "all" ? NonlinearFitParameters::All : NonlinearFitParameters::Nu;
  o.wall_exclusion = a.wall_exclusion;
  o.nu_estimator = a.nu_estimator;
  if (a.rheology) {
    ParamReader p = ParamReader::from_file(*a.rheology);
    const Rheology given = read_rheology(p);
    if (!std::holds_alternative<PowerLaw>(given.law))
      throw InputError(
          fmt::format("rheology {}: rheology.law must be \"power\" (mu_c, b, alpha)", a.rheology->string()));
    o.steps.given_law = std::get<PowerLaw>(given.law);
    o.steps.given_law_source = a.rheology->string();
    if (given.nu > 0) o.start_nu = given.nu;
  }
  o.validate(keyword);  // the rules, and words, of `nlrheo calibrate` and of a campaign group
  std::vector<std::string> skipped;
  auto profiles = calibration::read_profile_inputs(a.inputs, &skipped);
  Calibration c;
  {
    py::gil_scoped_release unlocked;
    c = run_calibration(std::move(profiles), o);
  }
  if (a.out) (void)write_calibration(*a.out, c, a.plot);
  // What `nlrheo calibrate` prints as warning lines (a fit not determined, a biased point ...).
  for (const auto& w : c.json["warnings"])
    if (PyErr_WarnEx(PyExc_UserWarning, w.get<std::string>().c_str(), 1) != 0) throw py::error_already_set();
  return c.json.dump();
}

}  // namespace

void bind_dem_and_calibrate(py::module_& m) {
  m.def("dem_run", &dem_run, py::arg("scene"), py::arg("out"), py::arg("resume") = false,
        py::arg("threads") = 1, py::arg("plot") = false, py::arg("progress") = nullptr,
        py::arg("interrupt_at_step") = 0);
  m.def(
      "calibrate",
      [](std::vector<fs::path> inputs, std::optional<fs::path> out, std::optional<double> alpha, bool mu_only,
         bool all_flowing, bool include_degenerate, std::optional<fs::path> rheology, double wall_exclusion,
         std::optional<std::string> nonlinear_fit, std::string nu_estimator, bool plot) {
        return calibrate(CalibrateArgs{std::move(inputs), std::move(out), alpha, mu_only, all_flowing,
                                       include_degenerate, plot, std::move(rheology), wall_exclusion,
                                       std::move(nonlinear_fit), std::move(nu_estimator)});
      },
      py::arg("inputs"), py::arg("out") = py::none(), py::arg("alpha") = py::none(),
      py::arg("mu_only") = false, py::arg("all_flowing") = false, py::arg("include_degenerate") = false,
      py::arg("rheology") = py::none(), py::arg("wall_exclusion") = 1.0,
      py::arg("nonlinear_fit") = py::none(), py::arg("nu_estimator") = "auto", py::arg("plot") = false);
}

}  // namespace nlrheo::python
