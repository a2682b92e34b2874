// What a coupled anti-plane solve reports: wall loads, the surface shear zone, field.csv,
// surface.csv, field.vtr and summary.json (docs/outputs.md).
#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "flow2d_residual.hpp"
#include "nlrheo/calibration/least_squares.hpp"
#include "nlrheo/core/version.hpp"
#include "nlrheo/io/vtk.hpp"
#include "nlrheo/solvers/flow2d.hpp"
#include "petsc_module.hpp"

namespace nlrheo {

namespace {

flow2d::CellState<double> state_at(const FlowSolution& sol, int i, int j) {
  const FlowScene& s = *sol.scene;
  const int dof = s.dof();
  auto get = [&](int ii, int jj, int k) { return sol.unknowns[s.index(ii, jj) * dof + k]; };
  const auto u = flow2d::load_stencil<double>(s, get, i, j);
  double R[3];
  flow2d::CellState<double> st;
  flow2d::cell_residual(s, i, j, u, R, &st);
  return st;
}

// Face slots of CellState: W, E, S, N.
constexpr int kWest = 0, kEast = 1, kSouth = 2;

}  // namespace

FlowBalance flow2d_balance(const FlowSolution& sol) {
  const FlowScene& s = *sol.scene;
  FlowBalance b;
  if (s.polar) {
    // Torque on the material through each wall face: 2 pi r^2 tau . n times its area element.
    for (int i = 0; i < s.n_x; ++i) {
      const auto st = state_at(sol, i, 0);
      const double T = 2 * M_PI * st.weight[kSouth] * st.flux[kSouth];
      if (s.bottom_velocity[i] > 0) b.driven += T;
      else b.resisting -= T;
    }
    for (int j = 0; j < s.n_z; ++j) {
      const auto outer = state_at(sol, s.n_x - 1, j);
      b.resisting -= 2 * M_PI * outer.weight[kEast] * outer.flux[kEast];
      if (s.wall(FlowSide::Left).velocity == VelocityWall::Fixed) {
        const auto inner = state_at(sol, 0, j);
        b.driven += 2 * M_PI * inner.weight[kWest] * inner.flux[kWest];
      }
    }
    b.balance_error = (b.driven - b.resisting) / b.driven;
  } else {
    // Forces per unit length down the slope on the whole width (twice the solved half).
    b.driving = s.body_force * s.W * s.h;
    for (int i = 0; i < s.n_x; ++i) {
      const auto st = state_at(sol, i, 0);
      b.base -= 2 * st.weight[kSouth] * st.flux[kSouth];
    }
    for (int j = 0; j < s.n_z; ++j) {
      const auto st = state_at(sol, 0, j);
      b.sidewalls -= 2 * st.weight[kWest] * st.flux[kWest];
    }
    b.balance_error = (b.driving - b.base - b.sidewalls) / b.driving;
  }
  return b;
}

ShearZone fit_shear_zone(const FlowSolution& sol) {
  const FlowScene& s = *sol.scene;
  ShearZone z;
  const int j = s.n_z - 1;
  std::vector<double> r(s.n_x), w(s.n_x);
  for (int i = 0; i < s.n_x; ++i) r[i] = s.x[i], w[i] = sol.v[s.index(i, j)] / s.Omega;
  // Start: the radius where omega/Omega crosses 1/2, and the distance from 0.84 to 0.16 over 2.
  auto crossing = [&](double level) {
    for (int i = 1; i < s.n_x; ++i)
      if ((w[i - 1] - level) * (w[i] - level) <= 0 && w[i - 1] != w[i])
        return r[i - 1] + (level - w[i - 1]) / (w[i] - w[i - 1]) * (r[i] - r[i - 1]);
    return std::nan("");
  };
  const double r_half = crossing(0.5), width = 0.5 * std::fabs(crossing(0.16) - crossing(0.84));
  if (!std::isfinite(r_half)) {
    z.message = "the surface profile does not cross omega/Omega = 1/2: no shear zone at the surface";
    return z;
  }
  calibration::LeastSquaresProblem problem;
  problem.n_params = 2, problem.n_residuals = r.size();
  problem.residual = [&](const Eigen::VectorXd& p, Eigen::VectorXd& res) {
    for (std::size_t k = 0; k < r.size(); ++k) res[k] = 0.5 * (1 - std::erf((r[k] - p[0]) / p[1])) - w[k];
  };
  problem.jacobian = [&](const Eigen::VectorXd& p, Eigen::MatrixXd& J) {
    for (std::size_t k = 0; k < r.size(); ++k) {
      const double x = (r[k] - p[0]) / p[1], g = std::exp(-x * x) / std::sqrt(M_PI);
      J(k, 0) = g / p[1], J(k, 1) = g * x / p[1];
    }
  };
  Eigen::VectorXd p0(2);
  p0 << r_half, std::isfinite(width) && width > 0 ? width : 2.0;
  const auto fit = calibration::solve_least_squares(problem, p0);
  z.fitted = fit.converged && fit.params[1] > 0;
  z.r_c = fit.params[0], z.W = std::fabs(fit.params[1]);
  z.r_c_error = fit.errors[0], z.W_error = fit.errors[1];
  z.message = z.fitted ? fmt::format("rms misfit {:.2e} of omega/Omega", std::sqrt(fit.chi2 / r.size()))
                       : fit.message;
  return z;
}

io::CsvTable flow2d_field_table(const FlowSolution& sol) {
  const FlowScene& s = *sol.scene;
  std::vector<double> x(s.cells()), z(s.cells());
  for (int j = 0; j < s.n_z; ++j)
    for (int i = 0; i < s.n_x; ++i) x[s.index(i, j)] = s.x[i], z[s.index(i, j)] = s.z[j];
  io::CsvTable t;
  t.add(s.polar ? "r" : "y", std::move(x));
  t.add("z", std::move(z));
  t.add(s.polar ? "omega" : "u", sol.v);
  t.add("I", sol.I);
  t.add("mu", sol.mu);
  t.add("P", s.P);
  if (!sol.g.empty()) t.add("g", sol.g);
  return t;
}

io::CsvTable flow2d_surface_table(const FlowSolution& sol) {
  // The top row of cells, h_z/2 below the surface. Stress free there because P = 0, the surface
  // keeps a shear rate (docs/numerics.md#coupled-flows): the top cell's value is the surface's to
  // O(h_z) under NGF, O(h_z^1.5) under the gradient law (|gamma_dot| ~ sqrt(depth)).
  const FlowScene& s = *sol.scene;
  std::vector<double> v(s.n_x);
  for (int i = 0; i < s.n_x; ++i) v[i] = sol.v[s.index(i, s.n_z - 1)] / (s.polar ? s.Omega : 1.0);
  io::CsvTable t;
  t.add(s.polar ? "r" : "y", s.x);
  t.add(s.polar ? "omega_over_Omega" : "u", std::move(v));
  return t;
}

std::string flow2d_vtr(const FlowSolution& sol) {
  const FlowScene& s = *sol.scene;
  std::vector<io::VtkArray> points = {
      {s.polar ? "omega" : "u", &sol.v}, {"I", &sol.I}, {"mu", &sol.mu}, {"P", &s.P}};
  if (!sol.g.empty()) points.push_back({"g", &sol.g});
  return io::rectilinear_vtr(
      s.x, s.z, points,
      fmt::format("nlrheo {} cross-section at cell centres: units d = rho = g = 1; VTK x is {}, "
                  "VTK y is z",
                  to_string(s.geometry), s.polar ? "r" : "y"));
}

nlohmann::json flow2d_summary(const FlowSolution& sol, const nlohmann::json& resolved) {
  const FlowScene& s = *sol.scene;
  nlohmann::json j;
  j["status"] = sol.converged ? "flowing" : "failed";
  j["geometry"] = to_string(s.geometry);
  j["model"] = to_string(s.rheology.model);
  j["solver"] = {{"method", sol.method},
                 {"converged", sol.converged},
                 {"message", sol.message},
                 {"newton_iterations", sol.newton_iterations},
                 {"pseudo_time_steps", sol.pseudo_time_steps},
                 {"residual_norm", sol.residual_norm},
                 {"residual_evaluations", sol.residual_evaluations},
                 {"ranks", sol.ranks},
                 {"malloc_huge_pages", petsc_module::malloc_huge_pages()},
                 {"seconds", sol.seconds}};
  nlohmann::json levels = nlohmann::json::array();
  for (const auto& l : sol.levels)
    levels.push_back({{"cells_x", l.n_x},
                      {"cells_z", l.n_z},
                      {"newton_iterations", l.newton_iterations},
                      {"pseudo_time_steps", l.pseudo_time_steps},
                      {"converged", l.converged},
                      {"linear", l.linear},
                      {"preconditioner_builds", l.preconditioner_builds},
                      {"seconds", l.seconds}});
  j["solver"]["levels"] = levels;  // the grid sequence, coarsest first (the last: NGF's start, if used)
  j["grid"] = {{"cells_x", s.n_x},
               {"cells_z", s.n_z},
               {"h_x", s.h_x},
               {"h_z", s.h_z},
               {"unknowns", s.cells() * s.dof()}};
  if (sol.converged) {
    const FlowBalance b = flow2d_balance(sol);
    if (s.polar) {
      const ShearZone z = fit_shear_zone(sol);
      j["shear_zone"] = {{"r_c", z.fitted ? nlohmann::json(z.r_c) : nlohmann::json(nullptr)},
                         {"W", z.fitted ? nlohmann::json(z.W) : nlohmann::json(nullptr)},
                         {"r_c_error", z.r_c_error},
                         {"W_error", z.W_error},
                         {"note", z.message}};
      j["torque"] = {{"driven", b.driven}, {"resisting", b.resisting}, {"balance_error", b.balance_error}};
      j["split_radius_on_grid"] = s.split_radius_on_grid;
    } else {
      double flux = 0;
      for (std::size_t c = 0; c < s.cells(); ++c) flux += 2 * sol.v[c] * s.h_x * s.h_z;
      j["flux"] = flux;
      j["u_surface_centre"] = sol.v[s.index(s.n_x - 1, s.n_z - 1)];
      j["force"] = {{"driving", b.driving},
                    {"base", b.base},
                    {"sidewalls", b.sidewalls},
                    {"balance_error", b.balance_error}};
    }
  }
  j["scene"] = resolved;
  j["version"] = kVersion;
  j["git_revision"] = kGitRevision;
  return j;
}

// The row and cell of the largest residual of `x` on `scene`'s grid, and where the gradient law
// asks for a negative stress ratio.
FlowSolution::Worst flow2d_worst_residual(const FlowScene& scene, const std::vector<double>& x) {
  const int dof = scene.dof();
  const char* const rows[3] = {"momentum", scene.rheology.is_ngf() ? "fluidity" : "kinematic", "non-local"};
  auto get = [&](int ii, int jj, int k) { return x[scene.index(ii, jj) * dof + k]; };
  FlowSolution::Worst w;
  double most_negative = 0;
  for (int j = 0; j < scene.n_z; ++j)
    for (int i = 0; i < scene.n_x; ++i) {
      const flow2d::Stencil<double> u = flow2d::load_stencil<double>(scene, get, i, j);
      double R[3];
      flow2d::CellState<double> st;
      flow2d::cell_residual(scene, i, j, u, R, &st);
      for (int k = 0; k < dof; ++k)
        if (std::fabs(R[k]) > w.value)
          w.row = rows[k], w.x = scene.x[i], w.z = scene.z[j], w.value = std::fabs(R[k]);
      if (st.law_ratio < 0) {
        ++w.negative_law_cells;
        if (st.law_ratio < most_negative)
          most_negative = st.law_ratio, w.negative_x = scene.x[i], w.negative_z = scene.z[j];
      }
    }
  return w;
}

}  // namespace nlrheo
