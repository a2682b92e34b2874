// Outputs of a 2D solve: the VTK RectilinearGrid, the CSV table and the summary JSON.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

#include <fmt/format.h>

#include "nlrheo/core/version.hpp"
#include "nlrheo/io/vtk.hpp"
#include "nlrheo/solvers/solve2d.hpp"
#include "petsc_module.hpp"

namespace nlrheo {

namespace {
std::vector<double> full_x(const StressField2D& f) {
  std::vector<double> v(f.size());
  for (int j = 0; j < f.n_z; ++j)
    for (int i = 0; i < f.n_x; ++i) v[f.index(i, j)] = f.x[i];
  return v;
}
std::vector<double> full_z(const StressField2D& f) {
  std::vector<double> v(f.size());
  for (int j = 0; j < f.n_z; ++j)
    for (int i = 0; i < f.n_x; ++i) v[f.index(i, j)] = f.z[j];
  return v;
}
nlohmann::json range(const std::vector<double>& v) {
  if (v.empty()) return nullptr;
  const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
  return {{"min", *lo}, {"max", *hi}};
}
}  // namespace

io::CsvTable field_table(const Solution2D& sol) {
  const StressField2D& f = *sol.field;
  io::CsvTable t;
  t.add("x", full_x(f));
  t.add("z", full_z(f));
  t.add("P", f.P);
  t.add("Y", f.Y);
  t.add("I", sol.I);
  t.add("gamma_dot", sol.gamma_dot);
  if (!sol.u.empty()) t.add("u", sol.u);
  if (!sol.g.empty()) t.add("g", sol.g);  // NGF: the fluidity itself (gamma_dot = g mu)
  return t;
}

std::string field_vtr(const Solution2D& sol) {
  const StressField2D& f = *sol.field;
  std::vector<io::VtkArray> points = {{"I", &sol.I}, {"gamma_dot", &sol.gamma_dot}, {"Y", &f.Y}, {"P", &f.P}};
  if (!sol.u.empty()) points.push_back({"u", &sol.u});
  if (!sol.s.empty()) points.push_back({"log_I", &sol.s});
  if (!sol.g.empty()) points.push_back({"g", &sol.g});
  return io::rectilinear_vtr(f.x, f.z, points, "nlrheo 2D field: units d = rho = 1; VTK y is the scene's z");
}

nlohmann::json summary2d_json(const Scene2D& scene, const nlohmann::json& resolved, const Solution2D& sol) {
  using nlohmann::json;
  const StressField2D& f = scene.field;
  json j;
  j["status"] = to_string(sol.status);
  j["message"] = sol.message;
  j["units"] = "d = rho = 1; stresses in the scene's pressure unit; time d sqrt(rho/P); u in d/time";
  j["geometry"] = "field2d";
  j["grid"] = {{"n_x", f.n_x},
               {"n_z", f.n_z},
               {"h_x", f.h_x},
               {"h_z", f.h_z},
               {"L_x", f.L_x},
               {"L_z", f.L_z},
               {"periodic_x", f.periodic_x},
               {"periodic_z", f.periodic_z},
               {"scheme", "second_order"}};
  j["boundary"] = json::object();
  for (Side side : {Side::Left, Side::Right, Side::Bottom, Side::Top})
    j["boundary"][to_string(side)] = to_string(scene.side(side).type);
  j["stress_source"] = scene.stress_source;
  const Newton2DResult& newton = sol.newton;
  j["solver"] = {{"method", sol.method},
                 {"ranks", sol.ranks},
                 {"malloc_huge_pages", petsc_module::malloc_huge_pages()},
                 {"seconds", sol.seconds},
                 {"preconditioner", to_string(resolve_preconditioner(f, scene.solver.preconditioner))},
                 {"ksp", "gmres"},
                 {"newton_iterations", newton.iterations},
                 {"krylov_iterations", newton.linear_iterations},
                 {"residual_evaluations", newton.residual_evaluations},
                 {"residual_norm", newton.residual_norm},
                 {"residual_history", newton.history},
                 {"reason", newton.reason},
                 {"pseudo_time_used", sol.used_pseudo_time}};
  if (!sol.levels.empty()) {  // the coarse grids of the sequence, coarsest first
    json levels = json::array();
    for (const auto& l : sol.levels)
      levels.push_back({{"n_x", l.n_x},
                        {"n_z", l.n_z},
                        {"newton_iterations", l.newton_iterations},
                        {"krylov_iterations", l.krylov_iterations},
                        {"converged", l.converged},
                        {"seconds", l.seconds}});
    j["solver"]["levels"] = levels;
  }
  if (const auto& march = sol.pseudo_time; sol.used_pseudo_time)
    j["solver"]["pseudo_time"] = {
        {"t", march.t}, {"steps", march.steps}, {"max_ds_dt", march.rate_norm}, {"message", march.message}};
  j["ranges"] = {{"Y", range(f.Y)}, {"P", range(f.P)}};
  if (sol.status != Status2D::Failed) {
    j["ranges"]["I"] = range(sol.I);
    j["ranges"]["gamma_dot"] = range(sol.gamma_dot);
    std::size_t above = 0;
    for (double y : f.Y) above += y > 1;
    j["fraction_above_yield"] = static_cast<double>(above) / static_cast<double>(f.size());
  }
  if (!sol.u.empty()) {
    j["velocity"] = {
        {"component", "u_y (anti-plane)"},
        {"range", range(sol.u)},
        {"gradient_mismatch", sol.velocity_mismatch},
        {"note", "least-squares potential of gamma_dot along the shear-stress direction; zero mean"}};
  }
  j["scene"] = resolved;
  j["version"] = kVersion;
  j["git_revision"] = kGitRevision;
  return j;
}

}  // namespace nlrheo
