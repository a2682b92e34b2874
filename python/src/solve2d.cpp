// `nlrheo.solve` of the 2D scenes: `geometry = "field2d"` (solvers/solve2d.hpp) and the coupled
// flows `split_bottom` and `channel` (solvers/flow2d.hpp). The same scene reader, solver, tables
// and writers as `nlrheo solve` (src/app/outputs.cpp), so the arrays are field.csv's columns and
// `write` writes the command line's files. Python shapes them (python/nlrheo/fields.py).
#include <memory>

#include <pybind11/numpy.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include "bindings.hpp"
#include "nlrheo/app/outputs.hpp"
#include "nlrheo/core/error.hpp"
#include "nlrheo/scene/flow2d.hpp"
#include "nlrheo/solvers/flow2d.hpp"
#include "nlrheo/solvers/solve2d.hpp"

namespace py = pybind11;

namespace nlrheo::python {

namespace {

// A solved field2d scene; the solution points into the scene, so both live here, in place.
struct Field2DResult {
  Scene2D scene;
  Solution2D solution;
  nlohmann::json summary;
  std::string source;
};

// A solved coupled flow (app::SolvedFlow keeps its solution's pointer to the scene).
struct FlowResult {
  app::SolvedFlow solved;
  nlohmann::json summary;
  explicit FlowResult(FlowScene s) : solved(std::move(s)) {}
};

py::dict table_dict(const io::CsvTable& t) {
  py::dict d;
  for (std::size_t k = 0; k < t.names.size(); ++k)
    d[py::str(t.names[k])] = py::array_t<double>(t.columns[k].size(), t.columns[k].data());
  return d;
}

std::shared_ptr<Field2DResult> solve_field2d(ParamReader& reader) {
  auto r = std::make_shared<Field2DResult>();
  r->scene = read_scene2d(reader);
  reader.finish();
  {
    py::gil_scoped_release unlocked;
    r->solution = solve_scene2d(r->scene);
  }
  r->summary = summary2d_json(r->scene, reader.resolved(), r->solution);
  r->source = reader.source_name();
  if (r->solution.status == Status2D::Failed) throw SolverError(r->solution.message);
  return r;
}

std::shared_ptr<FlowResult> solve_flow(ParamReader& reader) {
  auto r = std::make_shared<FlowResult>(read_flow2d(reader));
  reader.finish();
  {
    py::gil_scoped_release unlocked;
    r->solved.solution = solve_flow2d(r->solved.scene);
  }
  r->solved.solution.scene = &r->solved.scene;
  r->summary = flow2d_summary(r->solved.solution, reader.resolved());
  if (!r->solved.solution.converged) throw SolverError(r->solved.solution.message);
  return r;
}

}  // namespace

bool is_2d_scene(const SceneSource& s) {
  ParamReader r = s.reader();
  if (!r.has("scene.geometry")) return false;
  const std::string g = r.get_string("scene.geometry");
  return g == "field2d" || is_flow2d_geometry(g);
}

py::object solve_2d(const SceneSource& s) {
  ParamReader reader = s.reader();
  if (reader.get_string("scene.geometry") == "field2d") return py::cast(solve_field2d(reader));
  return py::cast(solve_flow(reader));
}

void bind_solve2d(py::module_& m) {
  py::class_<Field2DResult, std::shared_ptr<Field2DResult>>(m, "Field2DResult")
      .def("columns", [](const Field2DResult& r) { return table_dict(field_table(r.solution)); })
      .def("summary_json", [](const Field2DResult& r) { return r.summary.dump(); })
      .def_property_readonly("n_x", [](const Field2DResult& r) { return r.scene.field.n_x; })
      .def_property_readonly("n_z", [](const Field2DResult& r) { return r.scene.field.n_z; })
      .def_property_readonly("status", [](const Field2DResult& r) { return to_string(r.solution.status); })
      .def_property_readonly("message", [](const Field2DResult& r) { return r.solution.message; })
      .def(
          "write",
          [](const Field2DResult& r, const std::filesystem::path& out, bool plot) {
            std::vector<std::string> warnings;
            app::write_solve2d(out, r.scene, r.solution, r.summary, r.source, plot, warnings);
            return warnings;
          },
          py::arg("out"), py::arg("plot") = false);

  py::class_<FlowResult, std::shared_ptr<FlowResult>>(m, "FlowResult")
      .def("columns", [](const FlowResult& r) { return table_dict(flow2d_field_table(r.solved.solution)); })
      .def("surface", [](const FlowResult& r) { return table_dict(flow2d_surface_table(r.solved.solution)); })
      .def("summary_json", [](const FlowResult& r) { return r.summary.dump(); })
      .def_property_readonly("n_x", [](const FlowResult& r) { return r.solved.scene.n_x; })
      .def_property_readonly("n_z", [](const FlowResult& r) { return r.solved.scene.n_z; })
      .def_property_readonly(
          "status", [](const FlowResult& r) { return r.solved.solution.converged ? "flowing" : "failed"; })
      .def_property_readonly("message", [](const FlowResult& r) { return r.solved.solution.message; })
      .def(
          "write",
          [](const FlowResult& r, const std::filesystem::path& out, bool plot) {
            std::vector<std::string> warnings;
            app::write_flow2d(out, r.solved.solution, r.summary, plot, warnings);
            return warnings;
          },
          py::arg("out"), py::arg("plot") = false);

  m.def("is_2d_scene", &is_2d_scene, py::arg("scene"));
  m.def("solve_2d", &solve_2d, py::arg("scene"));
}

}  // namespace nlrheo::python
