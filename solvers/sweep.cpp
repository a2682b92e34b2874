#include "nlrheo/solvers/sweep.hpp"

#include <chrono>
#include <cmath>

#include <fmt/format.h>

#include "nlrheo/solvers/ngf1d.hpp"
#include "nlrheo/solvers/report.hpp"
#include "nlrheo/solvers/solve1d.hpp"
#include "nlrheo/solvers/threshold.hpp"

namespace nlrheo {

double flow_threshold_eigenvalue(const Scene& s) {
  if (walls_impose_flow(s) || s.rheology.nu == 0) return SweepRow::kNaN();
  const StressField1D f = build_stress_field(s);
  return lowest_eigenvalue(threshold_problem(f, s));
}

namespace {

// fit_seconds: the analysis's time when it ran the sinh fit (the rest is a few interpolations).
SweepRow make_row(double value, const Scene& scene, const Solution1D& sol, int solves, SweepAnalysis analysis,
                  calibration::SinhFitWorkspace* workspace, double* fit_seconds) {
  SweepRow row;
  row.value = value;
  row.status = to_string(sol.status);
  row.newton_iterations = sol.newton.iterations;
  row.solves = solves;
  row.used_pseudo_time = sol.used_pseudo_time;
  row.lambda_min = sol.lambda_min;
  row.message = sol.message;
  if (sol.status == FlowStatus::Static) row.flux = 0;
  if (sol.status == FlowStatus::Flowing && sol.u.size() == sol.field.z.size()) {
    const std::vector<double> w =
        quadrature_weights(sol.u.size(), sol.field.h, quadrature_order(scene.solver.scheme));
    row.flux = 0;
    for (std::size_t i = 0; i < w.size(); ++i) row.flux += w[i] * sol.u[i];
  }
  if (analysis == SweepAnalysis::None) {
    if (sol.status != FlowStatus::Failed) row.wall_velocity = sol.wall_velocity, row.tau = sol.tau;
    return row;
  }
  const auto t0 = std::chrono::steady_clock::now();
  const BulkAnalysis b = analyse_bulk(scene, sol, {analysis == SweepAnalysis::Full, workspace});
  if (b.has_fit) *fit_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  row.ell_analytic = b.analytic_ell;
  row.Y = b.Y_bulk;
  if (sol.status == FlowStatus::Failed) return row;
  row.wall_velocity = sol.wall_velocity;
  row.tau = sol.tau;
  row.I_center = b.I_center;
  row.I_edge = b.I_edge;
  row.edge_nonlinearity = b.edge_nonlinearity;
  if (b.has_fit && b.fit.converged) {
    row.ell_fit = b.fit.ell, row.ell_fit_err = b.fit.ell_err;
    row.gamma_dot_inf = b.fit.gamma_dot_inf, row.gamma_dot_inf_err = b.fit.gamma_dot_inf_err;
    row.fit_covariance = b.fit.covariance, row.fit_correlation = b.fit.correlation;
    row.fit_degenerate = b.fit.degenerate;
  }
  return row;
}

// Least-squares slope of ln ell against ln|Y - 1| for rows on one side of Y = 1.
void fit_exponent(const std::vector<SweepRow>& rows, bool above, double* slope, int* count) {
  std::vector<std::pair<double, double>> use;
  for (const auto& r : rows) {
    if (r.status != "flowing" || !(r.ell_fit > 0) || !std::isfinite(r.Y) || (r.Y > 1) != above || r.Y == 1)
      continue;
    use.emplace_back(std::log(std::fabs(r.Y - 1)), std::log(r.ell_fit));
  }
  *count = static_cast<int>(use.size());
  if (use.size() < 3) return;
  double mx = 0, my = 0;
  for (auto [x, y] : use) mx += x, my += y;
  mx /= use.size(), my /= use.size();
  double sxx = 0, sxy = 0;
  for (auto [x, y] : use) sxx += (x - mx) * (x - mx), sxy += (x - mx) * (y - my);
  *slope = sxy / sxx;
}

}  // namespace

SweepResult run_sweep(const std::string& param, const std::vector<double>& values,
                      const SceneBuilder& scene_at, const SweepOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  SweepResult out;
  out.param = param;
  std::unique_ptr<Solver1D> solver;
  calibration::SinhFitWorkspace fit_workspace(options.warm_fit);  // shared by the rows' fits
  std::vector<double> last_s;  // last flowing solution (continuation source)
  double last_value = 0;
  bool have_last = false;
  std::string previous_status;
  double previous_value = 0;

  auto solve_with = [&](const Scene& scene, std::span<const double> guess) {
    if (!solver || solver->scene().n != scene.n) solver = std::make_unique<Solver1D>(scene);
    else solver->set_scene(scene);
    ++out.solves;
    return solver->solve(guess);
  };

  for (std::size_t k = 0; k < values.size(); ++k) {
    const double v = values[k];
    Scene scene = scene_at(v);
    int solves = 0;
    Solution1D sol;
    bool done = false;
    if (have_last && static_cast<int>(last_s.size()) == scene.n) {
      // Warm start without the pseudo-time fallback: a failure here means "step too big".
      Scene warm = scene;
      warm.solver.pseudo_time = PseudoTimeMode::Never;
      sol = solve_with(warm, last_s), ++solves;
      done = sol.status != FlowStatus::Failed;
      // Step halving: walk from the last converged value towards v through intermediate values.
      for (int level = 1; !done && level <= options.max_halvings; ++level) {
        const int parts = 1 << level;
        std::vector<double> s = last_s;
        bool ok = true;
        for (int j = 1; j <= parts && ok; ++j) {
          Scene mid = scene_at(last_value + (v - last_value) * j / parts);
          mid.solver.pseudo_time = PseudoTimeMode::Never;
          sol = solve_with(mid, s), ++solves;
          ok = sol.status == FlowStatus::Flowing;
          if (ok) s = sol.s;
        }
        done = ok;
      }
      if (done) sol.message += fmt::format(" (continuation, {} solves)", solves);
    }
    if (!done) sol = solve_with(scene, {}), ++solves;  // cold start with the pseudo-time fallback

    // A static/flowing change since the previous row: locate the threshold.
    const std::string status = to_string(sol.status);
    if (k > 0 && ((previous_status == "static" && status == "flowing") ||
                  (previous_status == "flowing" && status == "static"))) {
      double a = previous_value, b = v;
      const double la = flow_threshold_eigenvalue(scene_at(a));
      if (std::isfinite(la)) {
        for (int it = 0; it < 60; ++it) {
          const double m = 0.5 * (a + b);
          const double lm = flow_threshold_eigenvalue(scene_at(m));
          ((lm >= 0) == (la >= 0) ? a : b) = m;
        }
        SweepRow t;
        t.value = 0.5 * (a + b);
        t.status = "transition";
        t.lambda_min = flow_threshold_eigenvalue(scene_at(t.value));
        t.message = fmt::format("{} <-> flowing: lowest eigenvalue changes sign at {} = {:.12g}", "static",
                                param, t.value);
        out.rows.push_back(t);
      }
    }
    const auto t_row = std::chrono::steady_clock::now();
    SweepRow row =
        make_row(v, solver->scene(), sol, solves, options.analysis, &fit_workspace, &out.fit_seconds);
    const auto t_done = std::chrono::steady_clock::now();
    out.analysis_seconds += std::chrono::duration<double>(t_done - t_row).count();
    // The row's scene is the target (halvings may have left the solver at it already).
    row.value = v;
    out.rows.push_back(row);
    if (sol.status == FlowStatus::Flowing && !sol.s.empty()) {
      last_s = sol.s, last_value = v, have_last = true;
    } else if (sol.status == FlowStatus::Static) {
      have_last = false;  // nothing to continue from
    }
    previous_status = status;
    previous_value = v;
    if (options.progress) options.progress(k + 1, values.size(), out.rows.back());
  }
  fit_exponent(out.rows, false, &out.exponent_below, &out.exponent_points_below);
  fit_exponent(out.rows, true, &out.exponent_above, &out.exponent_points_above);
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

std::string sweep_csv(const SweepResult& r) {
  auto num = [](double x) { return std::isfinite(x) ? fmt::format("{:.17g}", x) : std::string(); };
  std::string out = fmt::format(
      "{},status,Y,newton_iterations,solves,pseudo_time,ell_fit,ell_fit_err,gamma_dot_inf,gamma_dot_inf_err,"
      "cov_gd_ell,corr_gd_ell,fit_degenerate,ell_analytic,I_center,I_edge,edge_nonlinearity,wall_velocity,"
      "tau,"
      "lambda_min,flux\n",
      r.param);
  for (const auto& row : r.rows) {
    out += fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n", num(row.value),
                       row.status, num(row.Y), row.newton_iterations, row.solves,
                       row.used_pseudo_time ? 1 : 0, num(row.ell_fit), num(row.ell_fit_err),
                       num(row.gamma_dot_inf), num(row.gamma_dot_inf_err), num(row.fit_covariance),
                       num(row.fit_correlation), row.fit_degenerate ? 1 : 0, num(row.ell_analytic),
                       num(row.I_center), num(row.I_edge), num(row.edge_nonlinearity), num(row.wall_velocity),
                       num(row.tau), num(row.lambda_min), num(row.flux));
  }
  return out;
}

}  // namespace nlrheo
