// The `nlrheo._core` extension: the error types, scenes, `solve` and `sweep` (this file), the DEM
// and calibration (dem_calibrate.cpp). Everything goes through the same readers and writers as
// the command line, so a scene fails with the same message and writes the same files.
#include <memory>
#include <sstream>

#include <fmt/format.h>
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>
#include <toml++/toml.h>

#include "bindings.hpp"
#include "nlrheo/app/outputs.hpp"
#include "nlrheo/core/error.hpp"
#include "nlrheo/core/version.hpp"
#include "nlrheo/io/output.hpp"
#include "nlrheo/scene/flow2d.hpp"
#include "nlrheo/scene/scene.hpp"
#include "nlrheo/scene/scene2d.hpp"
#include "nlrheo/solvers/report.hpp"
#include "nlrheo/solvers/solve1d.hpp"
#include "nlrheo/solvers/sweep.hpp"

namespace py = pybind11;

namespace nlrheo::python {

ParamReader SceneSource::reader() const {
  ParamReader r = path.empty() ? ParamReader::from_string(text, source) : ParamReader::from_file(path);
  for (const auto& o : overrides) r.apply_override(o);
  return r;
}

namespace {

toml::array toml_array(const py::handle& seq);

// One Python value as a TOML node (bool before int: Python's bool is an int).
void insert_value(toml::table& t, const std::string& key, const py::handle& v) {
  if (py::isinstance<py::bool_>(v)) t.insert_or_assign(key, v.cast<bool>());
  else if (py::isinstance<py::int_>(v)) t.insert_or_assign(key, v.cast<long long>());
  else if (py::isinstance<py::float_>(v)) t.insert_or_assign(key, v.cast<double>());
  else if (py::isinstance<py::str>(v)) t.insert_or_assign(key, v.cast<std::string>());
  else if (py::isinstance<py::dict>(v)) {
    toml::table sub;
    for (const auto& [k, x] : v.cast<py::dict>()) insert_value(sub, py::str(k).cast<std::string>(), x);
    t.insert_or_assign(key, std::move(sub));
  } else if (py::isinstance<py::list>(v) || py::isinstance<py::tuple>(v))
    t.insert_or_assign(key, toml_array(v));
  else
    throw InputError(
        fmt::format("{} = {}: a scene value must be a number, a bool, a string, a list or a dict", key,
                    py::repr(v).cast<std::string>()));
}

toml::array toml_array(const py::handle& seq) {
  toml::array a;
  for (const auto& x : seq) {
    toml::table one;
    insert_value(one, "v", x);
    a.push_back(*one.get("v"));
  }
  return a;
}

// A 1D solve with what the command line writes from it.
struct SolveResult {
  Solution1D solution;
  nlohmann::json summary;
  std::string source;
};

py::array_t<double> to_numpy(const std::vector<double>& v) { return py::array_t<double>(v.size(), v.data()); }

SceneSource from_file(const std::string& path) {
  (void)ParamReader::from_file(path);  // the command line's message for a missing or malformed file
  SceneSource s;
  s.path = s.source = path;
  return s;
}

std::shared_ptr<SolveResult> solve(const SceneSource& s) {
  ParamReader reader = s.reader();
  const Scene scene = read_scene(reader);
  reader.finish();
  auto r = std::make_shared<SolveResult>();
  {
    py::gil_scoped_release unlocked;
    r->solution = solve_scene(scene);
  }
  const BulkAnalysis bulk = analyse_bulk(scene, r->solution);
  r->summary = summary_json(scene, reader.resolved(), r->solution, bulk);
  r->source = reader.source_name();
  if (r->solution.status == FlowStatus::Failed) throw SolverError(r->solution.message);
  return r;
}

// sweep(): the command line's continuation over `values` of `param`, every value validated first.
struct SweepOutcome {
  SweepResult result;
  nlohmann::json summary;
};

std::shared_ptr<SweepOutcome> sweep(const SceneSource& s, const std::string& param,
                                    const std::vector<double>& values,
                                    const std::function<void(std::size_t, std::size_t)>& progress) {
  if (values.empty()) throw InputError("values: at least one value is needed");
  nlohmann::json resolved;
  auto scene_at = [&](double v) {
    ParamReader r = s.reader();
    r.apply_override(fmt::format("{}={}", param, v), "param");  // shortest digits that read back as v
    Scene scene = read_scene(r);
    r.finish();
    if (resolved.is_null()) resolved = r.resolved();
    return scene;
  };
  for (std::size_t k = 0; k < values.size(); ++k) {
    try {
      scene_at(values[k]);
    } catch (const InputError& e) {
      // As `nlrheo sweep`: one value of many says which, unless the message names param's own value.
      const std::string what = e.what();
      if (values.size() == 1 || what.find("(param)") != std::string::npos ||
          what.find("given by param") != std::string::npos)
        throw;
      throw InputError(
          fmt::format("at {} = {} (value {} of {}): {}", param, values[k], k + 1, values.size(), what));
    }
  }
  auto out = std::make_shared<SweepOutcome>();
  SweepOptions opt;
  if (progress)
    opt.progress = [&](std::size_t done, std::size_t total, const SweepRow&) {
      py::gil_scoped_acquire locked;
      progress(done, total);
    };
  {
    py::gil_scoped_release unlocked;
    out->result = run_sweep(param, values, scene_at, opt);
  }
  out->summary = app::sweep_summary(out->result, values.size(), resolved);
  return out;
}

}  // namespace

std::string toml_from_dict(const py::dict& d) {
  toml::table root;
  for (const auto& [k, v] : d) {
    if (!py::isinstance<py::dict>(v))
      throw InputError(
          fmt::format("{}: the top level of a scene dict holds tables (dicts), e.g. {{\"cell\": {{...}}}}",
                      py::str(k).cast<std::string>()));
    insert_value(root, py::str(k).cast<std::string>(), v);
  }
  std::ostringstream os;
  os << root;
  return os.str();
}

void bind_scene_and_solve(py::module_& m) {
  py::class_<SceneSource>(m, "SceneSource")
      .def_static("from_file", &from_file, py::arg("path"))
      .def_static("from_toml",
                  [](std::string text, std::string source) {
                    return SceneSource{{}, std::move(text), std::move(source), {}};
                  })
      .def_static("from_dict",
                  [](const py::dict& d) {
                    return SceneSource{{}, toml_from_dict(d), "<dict>", {}};
                  })
      .def("with_override", &with_override, py::arg("assignment"))
      .def_readonly("path", &SceneSource::path)
      .def_readonly("source", &SceneSource::source)
      .def_readonly("overrides", &SceneSource::overrides)
      .def("resolved", [](const SceneSource& s) {
        ParamReader r = s.reader();
        const std::string g = r.has("scene.geometry") ? r.get_string("scene.geometry") : "";
        if (g == "field2d") (void)read_scene2d(r);
        else if (is_flow2d_geometry(g)) (void)read_flow2d(r);
        else (void)read_scene(r);
        return r.resolved().dump();
      });

  py::class_<SolveResult, std::shared_ptr<SolveResult>>(m, "SolveResult")
      .def("columns",
           [](const SolveResult& r) {
             py::dict d;
             const io::CsvTable t = profile_table(r.solution);
             for (std::size_t k = 0; k < t.names.size(); ++k) d[py::str(t.names[k])] = to_numpy(t.columns[k]);
             return d;
           })
      .def("summary_json", [](const SolveResult& r) { return r.summary.dump(); })
      .def_property_readonly("status", [](const SolveResult& r) { return to_string(r.solution.status); })
      .def_property_readonly("message", [](const SolveResult& r) { return r.solution.message; })
      .def(
          "write",
          [](const SolveResult& r, const std::filesystem::path& out, bool plot) {
            std::vector<std::string> warnings;
            app::write_solve1d(out, r.solution, r.summary, r.source, plot, warnings);
            return warnings;
          },
          py::arg("out"), py::arg("plot") = false);
  // 1D scenes here, field2d and the coupled flows in solve2d.cpp (a Field2DResult or FlowResult).
  m.def(
      "solve",
      [](const SceneSource& s) -> py::object { return is_2d_scene(s) ? solve_2d(s) : py::cast(solve(s)); },
      py::arg("scene"));

  py::class_<SweepOutcome, std::shared_ptr<SweepOutcome>>(m, "SweepOutcome")
      .def("csv", [](const SweepOutcome& s) { return sweep_csv(s.result); })
      .def("summary_json", [](const SweepOutcome& s) { return s.summary.dump(); })
      .def(
          "write",
          [](const SweepOutcome& s, const std::filesystem::path& out, bool plot) {
            std::vector<std::string> warnings;
            app::write_sweep(out, s.result, s.summary, plot, warnings);
            return warnings;
          },
          py::arg("out"), py::arg("plot") = false);
  m.def("sweep", &sweep, py::arg("scene"), py::arg("param"), py::arg("values"),
        py::arg("progress") = nullptr);
}

}  // namespace nlrheo::python

PYBIND11_MODULE(_core, m) {
  m.doc() = "nlrheo's C++ core; use the nlrheo package (python/nlrheo/__init__.py)";
  // Python exception types per exit-code class of the command line: InputError (exit 2),
  // NumericalError (exit 3), Error (any other library error, exit 3).
  static py::exception<nlrheo::Error> error(m, "Error", PyExc_RuntimeError);
  static py::exception<nlrheo::InputError> input_error(m, "InputError", error.ptr());
  static py::exception<nlrheo::NumericalError> numerical_error(m, "NumericalError", error.ptr());
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const nlrheo::InputError& e) {
      PyErr_SetString(input_error.ptr(), e.what());
    } catch (const nlrheo::NumericalError& e) {
      PyErr_SetString(numerical_error.ptr(), e.what());
    } catch (const nlrheo::Error& e) {
      PyErr_SetString(error.ptr(), e.what());
    }
  });
  nlrheo::python::bind_scene_and_solve(m);
  nlrheo::python::bind_dem_and_calibrate(m);
  nlrheo::python::bind_solve2d(m);
  // The program's version (`nlrheo --version`): nlrheo.__version__.
  m.attr("__version__") = nlrheo::kVersion;
  m.attr("git_revision") = nlrheo::kGitRevision;
}
