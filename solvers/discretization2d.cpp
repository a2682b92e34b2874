#include "nlrheo/solvers/discretization2d.hpp"

#include <cmath>

namespace nlrheo {

namespace {

template <class Law>
class LawDiscretization2D final : public Discretization2D {
 public:
  LawDiscretization2D(const Law& law, double nu, const StressField2D& f) : law_(law), nu_(nu) {
    field_ = &f;
    const double ix = 1 / (f.h_x * f.h_x), iz = 1 / (f.h_z * f.h_z);
    const double k = 1 / (ix + iz);
    wx_ = k * ix;
    wz_ = k * iz;
    c_ = k / nu;
    rate_ = nu / k;
  }

  std::unique_ptr<Discretization2D> on_field(const StressField2D& f) const override {
    return std::make_unique<LawDiscretization2D>(law_, nu_, f);
  }

  void residual(const double* s, const Patch2D& p, double* R) const override {
    const StressField2D& f = *field_;
    for (int j = p.zs; j < p.zs + p.zm; ++j)
      for (int i = p.xs; i < p.xs + p.xm; ++i) {
        const std::size_t node = f.index(i, j);
        const double s0 = s[p.ghosted(i, j)];
        double& r = R[p.owned(i, j)];
        if (!std::isnan(f.s_fixed[node])) {
          r = f.s_fixed[node] - s0;
          continue;
        }
        const Neighbours n = neighbours(i, j);
        const double aE = s[p.ghosted(n.e, j)] - s0, aW = s[p.ghosted(n.w, j)] - s0;
        const double aN = s[p.ghosted(i, n.n)] - s0, aS = s[p.ghosted(i, n.s)] - s0;
        const MuEval m = law_.at_log(s0);
        const double g = 1.0 - f.mu_a[node] / m.mu;
        r = wx_ * (std::expm1(aE) + std::expm1(aW)) + wz_ * (std::expm1(aN) + std::expm1(aS)) - c_ * g;
      }
  }

  void jacobian(const double* s, const Patch2D& p, JacobianSink& sink) const override {
    const StressField2D& f = *field_;
    JacobianRow row;
    for (int j = p.zs; j < p.zs + p.zm; ++j)
      for (int i = p.xs; i < p.xs + p.xm; ++i) {
        const std::size_t node = f.index(i, j);
        row.i = i, row.j = j, row.count = 0;
        auto add = [&](int ci, int cj, double v) {
          for (int k = 0; k < row.count; ++k)
            if (row.col_i[k] == ci && row.col_j[k] == cj) {  // a mirrored ghost is its neighbour
              row.value[k] += v;
              return;
            }
          row.col_i[row.count] = ci, row.col_j[row.count] = cj, row.value[row.count++] = v;
        };
        if (!std::isnan(f.s_fixed[node])) {
          add(i, j, -1.0);
          sink.row(row);
          continue;
        }
        const double s0 = s[p.ghosted(i, j)];
        const Neighbours n = neighbours(i, j);
        const double eE = wx_ * std::exp(s[p.ghosted(n.e, j)] - s0),
                     eW = wx_ * std::exp(s[p.ghosted(n.w, j)] - s0);
        const double eN = wz_ * std::exp(s[p.ghosted(i, n.n)] - s0),
                     eS = wz_ * std::exp(s[p.ghosted(i, n.s)] - s0);
        const MuEval m = law_.at_log(s0);
        const double q = f.mu_a[node] / m.mu;
        const double dg = q * m.I_dmu_dI / m.mu;  // d/ds (1 - mu_a/mu(e^s)), bounded for every s
        add(i, j, -(eE + eW + eN + eS) - c_ * dg);
        add(n.e, j, eE);
        add(n.w, j, eW);
        add(i, n.n, eN);
        add(i, n.s, eS);
        sink.row(row);
      }
  }

 private:
  struct Neighbours {
    int e, w, n, s;
  };
  // Periodic directions use the DMDA's ghost indices (-1, n); a Neumann side mirrors.
  Neighbours neighbours(int i, int j) const {
    const StressField2D& f = *field_;
    Neighbours r{i + 1, i - 1, j + 1, j - 1};
    if (!f.periodic_x) {
      if (i == 0) r.w = 1;
      if (i == f.n_x - 1) r.e = f.n_x - 2;
    }
    if (!f.periodic_z) {
      if (j == 0) r.s = 1;
      if (j == f.n_z - 1) r.n = f.n_z - 2;
    }
    return r;
  }

  Law law_;
  double nu_;
  double wx_ = 0, wz_ = 0, c_ = 0;
};

}  // namespace

std::unique_ptr<Discretization2D> make_discretization2d(const Rheology& r, const StressField2D& f) {
  return std::visit(
      [&](const auto& law) -> std::unique_ptr<Discretization2D> {
        using Law = std::decay_t<decltype(law)>;
        return std::make_unique<LawDiscretization2D<Law>>(law, r.nu, f);
      },
      r.law);
}

std::vector<double> ghosted_serial(const StressField2D& f, const double* s, Patch2D& p) {
  const int px = f.periodic_x ? 1 : 0, pz = f.periodic_z ? 1 : 0;
  p = Patch2D{0, f.n_x, 0, f.n_z, -px, f.n_x + 2 * px, -pz, f.n_z + 2 * pz};
  std::vector<double> g(static_cast<std::size_t>(p.gxm) * static_cast<std::size_t>(p.gzm));
  for (int j = p.gzs; j < p.gzs + p.gzm; ++j)
    for (int i = p.gxs; i < p.gxs + p.gxm; ++i) {
      const int ii = (i + f.n_x) % f.n_x, jj = (j + f.n_z) % f.n_z;
      g[p.ghosted(i, j)] = s[f.index(ii, jj)];
    }
  return g;
}

}  // namespace nlrheo
