#include "nlrheo/rheology/friction_law.hpp"

#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/core/value_ranges.hpp"

namespace nlrheo {

MuEval PowerLaw::at_log(double s) const noexcept {
  const double bIa = b * std::exp(alpha * s);
  return {mu_c + bIa, alpha * bIa};
}
double PowerLaw::mu(double I) const noexcept { return mu_c + b * std::pow(I, alpha); }
double PowerLaw::I_loc(double m) const noexcept {
  return m > mu_c ? std::pow((m - mu_c) / b, 1.0 / alpha) : 0.0;
}

MuEval JopLaw::at_log(double s) const noexcept {
  // I/(I + I_0) = 1/(1 + I_0 e^{-s}), written so that neither large nor small s overflows.
  const double r = (s > 0) ? I_0 * std::exp(-s) : 0.0;
  const double f = (s > 0) ? 1.0 / (1.0 + r) : std::exp(s) / (std::exp(s) + I_0);
  const double dmu = mu_2 - mu_s;
  return {mu_s + dmu * f, dmu * f * (1.0 - f)};
}
double JopLaw::mu(double I) const noexcept { return mu_s + (mu_2 - mu_s) * I / (I + I_0); }
double JopLaw::I_loc(double m) const noexcept {
  if (m <= mu_s) return 0.0;
  if (m >= mu_2) return std::numeric_limits<double>::infinity();
  return I_0 * (m - mu_s) / (mu_2 - m);
}

double critical_friction(const FrictionLaw& law) {
  return std::visit([](const auto& l) { return l.critical(); }, law);
}
double mu_of(const FrictionLaw& law, double I) {
  return std::visit([I](const auto& l) { return l.mu(I); }, law);
}
double I_loc_of(const FrictionLaw& law, double mu) {
  return std::visit([mu](const auto& l) { return l.I_loc(mu); }, law);
}
double max_friction(const FrictionLaw& law) {
  if (const auto* j = std::get_if<JopLaw>(&law)) return j->mu_2;
  return std::numeric_limits<double>::infinity();
}
double small_I_exponent(const FrictionLaw& law) {
  if (const auto* p = std::get_if<PowerLaw>(&law)) return p->alpha;
  return 1.0;
}

const char* to_string(RheologyModel m) { return m == RheologyModel::Ngf ? "ngf" : "gradient"; }

double NgfParams::g_loc(double mu, double P) const {
  return mu > mu_s ? std::sqrt(P) * (mu - mu_s) / (b * mu) : 0.0;
}
double NgfParams::inverse_xi2(double mu) const { return std::fabs(mu - mu_s) / (A * A); }

Rheology ngf_rheology(const NgfParams& ngf) {
  Rheology r;
  r.model = RheologyModel::Ngf;
  r.ngf = ngf;
  r.law = PowerLaw{ngf.mu_s, ngf.b, 1.0};
  r.nu = ngf.A * ngf.A / ngf.mu_s;
  return r;
}

namespace {
// NGF ranges: wide sanity bounds (value_ranges.hpp's rule: a value outside is a typo or a unit
// mistake). A is O(0.1..1) in the literature (glass beads 0.48); its length xi ~ A/sqrt(|mu - mu_s|).
constexpr Range kNgfA{1e-3, 1e3, "the NGF amplitude: 0.1 to 1 in the literature (glass beads 0.48)"};
constexpr Range kFriction{0, 10, "a friction coefficient: 0.1 to 1 for grains"};
constexpr Range kNgfB{0, 1e3, "the slope of mu(I) = mu_s + b I: O(1) for grains"};

// Keys that belong to one model only: given under the other, they are refused by name.
constexpr const char* kGradientOnly[] = {"rheology.law", "rheology.mu_c", "rheology.alpha",
                                         "rheology.nu",  "rheology.mu_2", "rheology.I_0"};

Rheology read_ngf(ParamReader& p) {
  for (const char* key : kGradientOnly)
    if (p.has(key)) p.fail(key, "is a key of the gradient model; not used with rheology.model = \"ngf\"");
  NgfParams g;
  g.A = p.get("rheology.A", rules::positive, kNgfA);
  g.mu_s = p.get("rheology.mu_s", rules::positive, kFriction);
  g.b = p.get("rheology.b", rules::positive, kNgfB);
  return ngf_rheology(g);
}
}  // namespace

Rheology read_rheology(ParamReader& p) {
  // Read only when present: a gradient scene's resolved keys (summary.json) stay as they were.
  if (p.has("rheology.model") &&
      p.get_choice("rheology.model", {"gradient", "ngf"}, std::string("gradient")) == "ngf")
    return read_ngf(p);
  if (p.has("rheology.A")) p.fail("rheology.A", "is a key of the NGF model; needs rheology.model = \"ngf\"");
  Rheology r;
  const std::string law = p.get_choice("rheology.law", {"power", "jop"}, std::string("power"));
  if (law == "power") {
    PowerLaw l{};
    l.mu_c = p.get("rheology.mu_c", rules::positive);
    l.b = p.get("rheology.b", rules::positive);
    l.alpha = p.get("rheology.alpha", rules::positive, ranges::kAlpha);
    r.law = l;
  } else {
    JopLaw l{};
    l.mu_s = p.get("rheology.mu_s", rules::positive);
    l.mu_2 = p.get_double("rheology.mu_2");
    if (!(l.mu_2 > l.mu_s)) p.fail("rheology.mu_2", fmt::format("must be > rheology.mu_s = {}", l.mu_s));
    l.I_0 = p.get("rheology.I_0", rules::positive);
    r.law = l;
  }
  r.nu = p.get("rheology.nu", rules::non_negative);
  if (r.nu != 0) p.in_range("rheology.nu", r.nu, ranges::kNu);
  return r;
}

double relaxation_length(const Rheology& r, double Y) {
  if (r.is_ngf()) {
    const double dmu = std::fabs(Y - 1) * r.ngf.mu_s;
    return dmu == 0 ? std::numeric_limits<double>::infinity() : r.ngf.A / std::sqrt(dmu);
  }
  if (Y < 1) return std::sqrt(r.nu / (1.0 - Y));
  if (Y == 1) return std::numeric_limits<double>::infinity();
  // Linearise nu I'' = I (1 - mu_a/mu(I)) about I_b = I_loc(mu_a):
  // nu dI'' = I_b mu_a mu'(I_b)/mu_b^2 dI = (I mu')/mu_b dI  (mu_a = mu_b there),
  // so l^2 = nu mu_b / (I mu')(I_b). For the power law: nu Y mu_c/(alpha (Y-1) mu_c).
  const double mu_c = critical_friction(r.law);
  const double mu_b = Y * mu_c;
  const double I_b = I_loc_of(r.law, mu_b);
  if (!std::isfinite(I_b)) return std::numeric_limits<double>::quiet_NaN();
  const MuEval e = std::visit([I_b](const auto& l) { return l.at_log(std::log(I_b)); }, r.law);
  return std::sqrt(r.nu * mu_b / e.I_dmu_dI);
}

}  // namespace nlrheo
