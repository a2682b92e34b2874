#include "nlrheo/solvers/report.hpp"

#include <cmath>

#include "nlrheo/core/version.hpp"

namespace nlrheo {

namespace {
constexpr double kFitSpacing = 0.25;  // d: the bulk fit's sampling of u(z)

// Four-point Lagrange interpolation of f at z on the uniform grid (fourth order).
double interpolate_cubic(const StressField1D& field, const std::vector<double>& f, double z) {
  const double x = (z - field.z.front()) / field.h;
  const auto n = static_cast<long>(f.size());
  long i = static_cast<long>(std::floor(x)) - 1;
  i = std::clamp(i, 0L, n - 4);
  const double t = x - static_cast<double>(i);
  double result = 0;
  for (int k = 0; k < 4; ++k) {
    double w = 1;
    for (int j = 0; j < 4; ++j)
      if (j != k) w *= (t - j) / (k - j);
    result += w * f[static_cast<std::size_t>(i + k)];
  }
  return result;
}

// Linear interpolation of ln I at z (grid is uniform and increasing); -inf-safe for I = 0.
double interpolate_I(const Solution1D& sol, double z) {
  const auto& zz = sol.field.z;
  const double h = sol.field.h;
  double x = (z - zz.front()) / h;
  x = std::clamp(x, 0.0, static_cast<double>(zz.size() - 1));
  const auto i = std::min(static_cast<std::size_t>(x), zz.size() - 2);
  const double t = x - static_cast<double>(i);
  const double a = sol.I[i], b = sol.I[i + 1];
  if (a <= 0 || b <= 0) return (1 - t) * a + t * b;
  return std::exp((1 - t) * std::log(a) + t * std::log(b));
}
}  // namespace

BulkAnalysis analyse_bulk(const Scene& scene, const Solution1D& sol, const BulkOptions& options) {
  BulkAnalysis b;
  const bool cell = scene.is<ShearCellParams>();
  // Under velocity control the solve found the stress; otherwise it is the scene's.
  b.Y_bulk = (sol.Y_parameter > 0 && !scene.is<InclineParams>()) ? sol.Y_parameter : bulk_Y(scene);
  b.analytic_ell = relaxation_length(scene.rheology, b.Y_bulk);
  const double mu_c = critical_friction(scene.rheology.law);
  const double mu_a = b.Y_bulk * mu_c;
  b.I_bulk_local = I_loc_of(scene.rheology.law, mu_a);
  if (sol.status == FlowStatus::Failed || sol.I.empty()) return b;
  // Centre and bulk edge: the cell's z = 0 and H/2; elsewhere the middle and the top of the domain.
  const double z_mid = cell ? 0.0 : 0.5 * (sol.field.z.front() + sol.field.z.back());
  const double z_edge = cell ? scene.as<ShearCellParams>().H / 2 : sol.field.z.back();
  b.I_center = interpolate_I(sol, z_mid);
  b.I_edge = interpolate_I(sol, z_edge);
  b.edge_nonlinearity =
      (mu_a == mu_c)
          ? std::numeric_limits<double>::infinity()
          : std::fabs(mu_of(scene.rheology.law, b.I_edge) - mu_of(scene.rheology.law, b.I_bulk_local)) /
                std::fabs(mu_a - mu_c);
  b.linear_regime = b.edge_nonlinearity < 0.1;
  if (options.fit && cell && sol.status == FlowStatus::Flowing && scene.rheology.nu > 0) {
    // Sample u at fixed heights z_k = -H/2 + k d/4 (like DEM bins a quarter grain wide),
    // interpolated with a cubic from the grid: the fit then sees the same data whatever the
    // resolution, so fit.ell converges with the grid, and it costs the same at n = 10^5.
    const double H = scene.as<ShearCellParams>().H;
    const int m = static_cast<int>(std::floor(H / kFitSpacing + 1e-9));
    std::vector<double> zs, us;
    for (int k = 0; k <= m; ++k) {
      const double z = -H / 2 + (k == m ? H : k * kFitSpacing);
      zs.push_back(z);
      us.push_back(interpolate_cubic(sol.field, sol.u, z));
    }
    b.fit = calibration::fit_sinh_profile(zs, us, {}, H, options.workspace);
    b.has_fit = true;
  }
  return b;
}

io::CsvTable profile_table(const Solution1D& sol) {
  io::CsvTable t;
  const bool polar = !sol.field.r.empty();
  t.add(polar ? "r" : "z", sol.field.z);
  t.add("P", sol.field.P);
  t.add("Y", sol.field.Y);
  t.add("I", sol.I);
  t.add("gamma_dot", sol.gamma_dot);
  if (polar) t.add("omega", sol.omega);
  t.add(polar ? "u_theta" : "u", sol.u);
  return t;
}

nlohmann::json summary_json(const Scene& scene, const nlohmann::json& resolved, const Solution1D& sol,
                            const BulkAnalysis& b) {
  using nlohmann::json;
  json j;
  j["status"] = to_string(sol.status);
  j["message"] = sol.message;
  j["units"] = "d = rho = 1; stresses in the scene's pressure unit; time d sqrt(rho/P); u in d/time";
  j["geometry"] = to_string(scene.geometry);
  j["grid"] = {{"n", sol.field.z.size()}, {"h", sol.field.h}, {"scheme", to_string(scene.solver.scheme)}};
  j["solver"] = {{"method", sol.method},
                 {"newton_iterations", sol.newton.iterations},
                 {"residual_evaluations", sol.newton.residual_evaluations},
                 {"residual_norm", sol.newton.residual_norm},
                 {"residual_history", sol.newton.history},
                 {"reason", sol.newton.reason},
                 {"pseudo_time_used", sol.used_pseudo_time}};
  if (scene.solver.scheme == Scheme::Compact6) j["solver"]["correction_passes"] = sol.corrections;
  if (sol.used_pseudo_time)
    j["solver"]["pseudo_time"] = {{"t", sol.pseudo_time.t},
                                  {"steps", sol.pseudo_time.steps},
                                  {"max_ds_dt", sol.pseudo_time.rate_norm},
                                  {"message", sol.pseudo_time.message}};
  if (std::isfinite(sol.lambda_min)) j["lambda_min"] = sol.lambda_min;
  j["tau"] = sol.tau;
  j["Y_parameter"] = {{"key", stress_parameter_key(scene.geometry)}, {"value", sol.Y_parameter}};
  if (scene.U_target)
    j["velocity_control"] = {{"U_target", *scene.U_target}, {"outer_iterations", sol.outer_iterations}};
  if (sol.status != FlowStatus::Failed) j["wall_velocity"] = sol.wall_velocity;
  j["analytic"] = {{"Y", b.Y_bulk}, {"ell", b.analytic_ell}, {"I_local", b.I_bulk_local}};
  if (sol.status != FlowStatus::Failed)
    j["bulk"] = {{"I_center", b.I_center},
                 {"I_edge", b.I_edge},
                 {"edge_nonlinearity", b.edge_nonlinearity},
                 {"linear_regime", b.linear_regime}};
  if (b.has_fit) {
    const auto& f = b.fit;
    j["fit"] = {{"ell", f.ell},
                {"ell_err", f.ell_err},
                {"gamma_dot_inf", f.gamma_dot_inf},
                {"gamma_dot_inf_err", f.gamma_dot_inf_err},
                {"covariance", f.covariance},
                {"correlation", f.correlation},
                {"u_edge", f.u_edge},
                {"u_center", f.u_center},
                {"rms_residual", f.rms_residual},
                {"points", f.points},
                {"converged", f.converged},
                {"degenerate", f.degenerate},
                {"correlated", f.correlated},
                {"message", f.message}};
  }
  j["scene"] = resolved;
  j["version"] = kVersion;
  j["git_revision"] = kGitRevision;
  return j;
}

}  // namespace nlrheo
