#pragma once
/// Local friction laws mu(I) = tau/P of dense granular flow, and the non-local rheology.
///
/// I = |gamma_dot| d / sqrt(P/rho) is the inertial number (units d = rho = P = 1).
///
/// Laws are evaluated in the log variable s = ln I: mu and I dmu/dI stay finite down to
/// I = 0 (where dmu/dI itself is infinite for alpha < 1), so no infinite intermediate appears.
///
/// Reference: Bouzid, Trulsson, Claudin, Clement, Andreotti, PRL 111, 238301 (2013).
#include <string>
#include <variant>

namespace nlrheo {
class ParamReader;

/// mu and I dmu/dI at one inertial number.
struct MuEval {
  double mu;
  double I_dmu_dI;
};

/// The paper's law: mu(I) = mu_c + b I^alpha  (mu_c > 0, b > 0, alpha > 0).
/// Paper values: frictional 0.267, 1.148, 1.0; frictionless 0.094, 0.518, 0.5.
struct PowerLaw {
  double mu_c, b, alpha;

  MuEval at_log(double s) const noexcept;  ///< at I = exp(s); I^alpha = exp(alpha s)
  double mu(double I) const noexcept;
  /// Local inverse: I_loc(mu) = ((mu - mu_c)/b)^(1/alpha) for mu > mu_c, else 0.
  double I_loc(double mu) const noexcept;
  double critical() const noexcept { return mu_c; }
};

/// Jop-Forterre-Pouliquen: mu(I) = mu_s + (mu_2 - mu_s)/(1 + I_0/I)  (0 < mu_s < mu_2, I_0 > 0).
/// Saturates at mu_2: stress ratios >= mu_2 have no steady local flow.
struct JopLaw {
  double mu_s, mu_2, I_0;

  MuEval at_log(double s) const noexcept;
  double mu(double I) const noexcept;
  /// Local inverse: I_0 (mu - mu_s)/(mu_2 - mu) for mu_s < mu < mu_2; 0 below; +inf above.
  double I_loc(double mu) const noexcept;
  double critical() const noexcept { return mu_s; }
};

using FrictionLaw = std::variant<PowerLaw, JopLaw>;

/// mu_c of any law (mu_s for Jop): the yield parameter is Y = tau/(P mu_c).
double critical_friction(const FrictionLaw& law);
double mu_of(const FrictionLaw& law, double I);
double I_loc_of(const FrictionLaw& law, double mu);
/// The largest stress ratio the law can carry in steady flow (+inf for the power law).
double max_friction(const FrictionLaw& law);
/// The exponent that sets l_> near yield: alpha for the power law, 1 for Jop
/// (mu - mu_s ~ (mu_2 - mu_s) I / I_0 as I -> 0).
double small_I_exponent(const FrictionLaw& law);

/// Which non-local model a scene solves (docs/physics.md#ngf).
///   Gradient: the paper's law above, in I (Newton on ln I).
///   Ngf: the nonlocal granular fluidity of Kamrin & Koval (PRL 108, 178301, 2012) and Henann &
///        Kamrin (PNAS 110, 6730, 2013): gamma_dot = g mu, xi^2 Laplacian(g) = g - g_loc with
///        g_loc = sqrt(P) (mu - mu_s)/(b mu) above mu_s (0 below), xi = A / sqrt(|mu - mu_s|).
///        Linear in g for a given stress field: one direct solve (solvers/ngf1d.hpp).
enum class RheologyModel { Gradient, Ngf };
const char* to_string(RheologyModel m);

/// NGF parameters (glass beads, Henann & Kamrin 2013: A = 0.48, mu_s = 0.3819, b = 0.9377).
struct NgfParams {
  double A = 0, mu_s = 0, b = 0;
  /// g_loc at stress ratio mu and pressure P (units d = rho = 1).
  double g_loc(double mu, double P) const;
  /// 1/xi^2 = |mu - mu_s| / A^2 (per d^2): the coefficient of the fluidity equation.
  double inverse_xi2(double mu) const;
};

/// The non-local rheology: Y = mu(I)/mu_c (1 - nu d^2 Laplacian(I)/I), or NGF.
///
/// Under NGF the gradient-model fields carry the mapping near yield (issue 17; docs/physics.md#ngf):
/// law = PowerLaw{mu_s, b, 1} (the NGF local law mu = mu_s + b I) and nu = A^2/mu_s (so l = xi
/// below yield), so that everything that only needs mu_c, the local law or a length scale (Y,
/// bulk analysis, flow threshold, sweeps) works for both models unchanged.
struct Rheology {
  FrictionLaw law;
  double nu = 0;  ///< non-local constant (paper: 7.83 frictionless, 8.08 frictional)
  RheologyModel model = RheologyModel::Gradient;
  NgfParams ngf{};  ///< model == Ngf only
  bool is_ngf() const { return model == RheologyModel::Ngf; }
};

/// The Rheology of NGF parameters, with the gradient-model fields mapped (see Rheology).
Rheology ngf_rheology(const NgfParams& ngf);

/// Reads [rheology]: model = "gradient" (default; law = "power" (mu_c, b, alpha) or "jop"
/// (mu_s, mu_2, I_0), and nu) or model = "ngf" (A, mu_s, b, each > 0). A key of the other model
/// is refused naming it (InputError, exit 2). `rheology.model` is read only when present, so a
/// gradient scene's resolved keys are what they were before NGF existed.
Rheology read_rheology(ParamReader& p);

/// Analytic relaxation lengths (units of d) of the linearised law about a uniform state.
///   l_> = sqrt(Y nu / (alpha (Y - 1)))  for Y > 1   (power law; for a general law the
///         linearisation gives sqrt(Y nu / (Y - 1) * (mu - mu_c)/(I dmu/dI)) at I = I_loc)
///   l_< = sqrt(nu / (1 - Y))            for Y < 1
/// +inf at Y = 1. The general-law form is used, so Jop gets its own exact value.
/// NGF: xi = A / sqrt(|mu - mu_s|) on both sides, mu = Y mu_s.
double relaxation_length(const Rheology& r, double Y);

}  // namespace nlrheo
