#pragma once
// Forward-mode dual numbers with N partial derivatives: the coupled flow's residual is written
// once as a template and evaluated on doubles (the residual) or on Dual<N> (its exact Jacobian
// row, one partial per unknown of the 5-cell stencil). A finite-difference Jacobian would not
// do: the shear rate is a difference of velocities that can be 1e-20 of the velocity itself
// in a creeping region, far below any perturbation a difference quotient could take.
#include <array>
#include <cmath>

namespace nlrheo::ad {

template <int N>
struct Dual {
  double v = 0;
  std::array<double, N> d{};
  Dual() = default;
  Dual(double value) : v(value) {}  // NOLINT: constants mix freely with duals
  static Dual variable(double value, int k) {
    Dual x(value);
    x.d[k] = 1;
    return x;
  }
};

inline double value(double x) { return x; }
template <int N>
double value(const Dual<N>& x) {
  return x.v;
}

// The chain rule for a function with value f and derivative df at x.v.
template <int N>
Dual<N> chain(const Dual<N>& x, double f, double df) {
  Dual<N> r(f);
  for (int k = 0; k < N; ++k) r.d[k] = df * x.d[k];
  return r;
}

template <int N>
Dual<N> operator-(const Dual<N>& a) {
  return chain(a, -a.v, -1.0);
}
template <int N>
Dual<N> operator+(const Dual<N>& a, const Dual<N>& b) {
  Dual<N> r(a.v + b.v);
  for (int k = 0; k < N; ++k) r.d[k] = a.d[k] + b.d[k];
  return r;
}
template <int N>
Dual<N> operator-(const Dual<N>& a, const Dual<N>& b) {
  Dual<N> r(a.v - b.v);
  for (int k = 0; k < N; ++k) r.d[k] = a.d[k] - b.d[k];
  return r;
}
template <int N>
Dual<N> operator*(const Dual<N>& a, const Dual<N>& b) {
  Dual<N> r(a.v * b.v);
  for (int k = 0; k < N; ++k) r.d[k] = a.d[k] * b.v + a.v * b.d[k];
  return r;
}
template <int N>
Dual<N> operator/(const Dual<N>& a, const Dual<N>& b) {
  Dual<N> r(a.v / b.v);
  for (int k = 0; k < N; ++k) r.d[k] = (a.d[k] - r.v * b.d[k]) / b.v;
  return r;
}
template <int N>
Dual<N> operator+(const Dual<N>& a, double b) {
  Dual<N> r = a;
  r.v += b;
  return r;
}
template <int N>
Dual<N> operator+(double a, const Dual<N>& b) {
  return b + a;
}
template <int N>
Dual<N> operator-(const Dual<N>& a, double b) {
  return a + (-b);
}
template <int N>
Dual<N> operator-(double a, const Dual<N>& b) {
  return chain(b, a - b.v, -1.0);
}
template <int N>
Dual<N> operator*(const Dual<N>& a, double b) {
  return chain(a, a.v * b, b);
}
template <int N>
Dual<N> operator*(double a, const Dual<N>& b) {
  return b * a;
}
template <int N>
Dual<N> operator/(const Dual<N>& a, double b) {
  return chain(a, a.v / b, 1.0 / b);
}
template <int N>
Dual<N> operator/(double a, const Dual<N>& b) {
  const double r = a / b.v;
  return chain(b, r, -r / b.v);
}
template <int N>
bool operator<(const Dual<N>& a, double b) {
  return a.v < b;
}
template <int N>
bool operator>(const Dual<N>& a, double b) {
  return a.v > b;
}
template <int N>
bool operator>=(const Dual<N>& a, double b) {
  return a.v >= b;
}

template <int N>
Dual<N> exp(const Dual<N>& x) {
  const double e = std::exp(x.v);
  return chain(x, e, e);
}
template <int N>
Dual<N> expm1(const Dual<N>& x) {
  return chain(x, std::expm1(x.v), std::exp(x.v));
}
template <int N>
Dual<N> log(const Dual<N>& x) {
  return chain(x, std::log(x.v), 1.0 / x.v);
}
template <int N>
Dual<N> sqrt(const Dual<N>& x) {
  const double s = std::sqrt(x.v);
  return chain(x, s, 0.5 / s);
}
template <int N>
Dual<N> fabs(const Dual<N>& x) {
  return chain(x, std::fabs(x.v), x.v < 0 ? -1.0 : 1.0);
}
template <int N>
Dual<N> sinh(const Dual<N>& x) {
  return chain(x, std::sinh(x.v), std::cosh(x.v));
}
template <int N>
Dual<N> pow(const Dual<N>& x, double p) {
  const double f = std::pow(x.v, p);
  return chain(x, f, p * f / x.v);
}

}  // namespace nlrheo::ad
