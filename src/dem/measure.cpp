#include "nlrheo/dem/measure.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace nlrheo::dem {

namespace {
constexpr double kPi = 3.14159265358979323846;

// Area of a disk (centre zc, radius r) below the line z = h.
double area_below(double h, double zc, double r) {
  const double u = std::clamp((h - zc) / r, -1.0, 1.0);
  return r * r * (std::asin(u) + u * std::sqrt(1.0 - u * u) + 0.5 * kPi);
}

MeanErr block_stats(const std::vector<double>& v) {
  MeanErr m;
  std::size_t n = 0;
  double s = 0;
  for (double x : v)
    if (std::isfinite(x)) {
      s += x;
      ++n;
    }
  if (n == 0) return {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::quiet_NaN()};
  m.mean = s / static_cast<double>(n);
  if (n < 2) {
    m.err = std::numeric_limits<double>::quiet_NaN();
    return m;
  }
  double q = 0;
  for (double x : v)
    if (std::isfinite(x)) q += (x - m.mean) * (x - m.mean);
  m.err = std::sqrt(q / static_cast<double>(n - 1) / static_cast<double>(n));
  return m;
}
}  // namespace

ProfileAccumulator::ProfileAccumulator(double z_lo, double z_hi, double bin, int blocks,
                                       std::uint64_t total_samples)
    : z_lo_(z_lo), bin_(bin), blocks_(blocks), total_(total_samples) {
  nbins_ = static_cast<std::size_t>(std::max(1.0, std::ceil((z_hi - z_lo) / bin - 1e-9)));
  sums_.assign(static_cast<std::size_t>(blocks_) * nbins_ * kQ, 0.0);
  wall_.assign(static_cast<std::size_t>(blocks_) * kW, 0.0);
  count_.assign(static_cast<std::size_t>(blocks_), 0);
}

void ProfileAccumulator::sample(const System& sys) {
  const State& s = sys.state();
  const std::size_t nb = nbins_;
  for (auto* v : {&s_a_, &s_vx_, &s_vz_, &s_vxx_, &s_vzz_, &s_vxz_}) v->assign(nb, 0.0);
  std::size_t block = static_cast<std::size_t>(samples_ * static_cast<std::uint64_t>(blocks_) /
                                               std::max<std::uint64_t>(total_, 1));
  block = std::min(block, static_cast<std::size_t>(blocks_ - 1));
  double* S = sums_.data() + block * nb * kQ;
  const double A = s.Lx * bin_;
  area_ = A;

  for (std::size_t p = 0; p < s.n_free; ++p) {
    const double zc = s.z[p], r = s.r[p];
    const long k0 = static_cast<long>(std::floor((zc - r - z_lo_) / bin_));
    const long k1 = static_cast<long>(std::floor((zc + r - z_lo_) / bin_));
    const double vx = s.vx[p], vz = s.vz[p];
    for (long k = std::max(k0, 0L); k <= std::min(k1, static_cast<long>(nb) - 1); ++k) {
      const double lo = z_lo_ + static_cast<double>(k) * bin_;
      const double a = area_below(lo + bin_, zc, r) - area_below(lo, zc, r);
      const std::size_t kk = static_cast<std::size_t>(k);
      s_a_[kk] += a;
      s_vx_[kk] += a * vx;
      s_vz_[kk] += a * vz;
      s_vxx_[kk] += a * vx * vx;
      s_vzz_[kk] += a * vz * vz;
      s_vxz_[kk] += a * vx * vz;
    }
  }
  for (std::size_t k = 0; k < nb; ++k) {
    double* q = S + k * kQ;
    q[0] += s_a_[k];
    q[1] += s_vx_[k];
    if (s_a_[k] > 0) {
      q[2] += (s_vxx_[k] - s_vx_[k] * s_vx_[k] / s_a_[k]) / A;
      q[3] += (s_vzz_[k] - s_vz_[k] * s_vz_[k] / s_a_[k]) / A;
      q[4] += (s_vxz_[k] - s_vx_[k] * s_vz_[k] / s_a_[k]) / A;
    }
  }
  const auto pv = sys.pairs();
  for (std::size_t c = 0; c < pv.n; ++c) {
    const double fx = pv.fx[c], fz = pv.fz[c];
    if (fx == 0 && fz == 0) continue;
    const std::size_t i = static_cast<std::size_t>(pv.i[c]), j = static_cast<std::size_t>(pv.j[c]);
    const double lx = s.x[i] - s.x[j] + pv.sx[c], lz = s.z[i] - s.z[j] + pv.sz[c];
    const double sxx = lx * fx / A, szz = lz * fz / A, sxz = 0.5 * (lx * fz + lz * fx) / A;
    // Spread the contact's virial along its branch line between the two centres, each slab
    // getting the fraction of the line inside it: the stress so obtained is the force carried
    // across planes of constant z, so that it stays smooth on slabs thinner than a grain.
    const double za = s.z[i] - lz, zb = s.z[i];
    const double lo = std::min(za, zb), hi = std::max(za, zb);
    const double span = hi - lo;
    if (span < 1e-9 * bin_) {
      const long k = static_cast<long>(std::floor((lo - z_lo_) / bin_));
      if (k < 0 || k >= static_cast<long>(nb)) continue;
      double* q = S + static_cast<std::size_t>(k) * kQ;
      q[5] += sxx;
      q[6] += szz;
      q[7] += sxz;
      continue;
    }
    const long k0 = std::max(0L, static_cast<long>(std::floor((lo - z_lo_) / bin_)));
    const long k1 = std::min(static_cast<long>(nb) - 1, static_cast<long>(std::floor((hi - z_lo_) / bin_)));
    for (long k = k0; k <= k1; ++k) {
      const double b0 = z_lo_ + static_cast<double>(k) * bin_;
      const double frac = (std::min(hi, b0 + bin_) - std::max(lo, b0)) / span;
      if (frac <= 0) continue;
      double* q = S + static_cast<std::size_t>(k) * kQ;
      q[5] += frac * sxx;
      q[6] += frac * szz;
      q[7] += frac * sxz;
    }
  }
  const auto wf = sys.wall_forces();
  double top_z = 0;
  for (std::size_t p = s.n_free + s.n_bottom; p < s.size(); ++p) top_z += s.z[p];
  if (s.n_top > 0) top_z /= static_cast<double>(s.n_top);
  double* W = wall_.data() + block * kW;
  W[0] += wf.top_fz / s.Lx;
  W[1] += -wf.bottom_fz / s.Lx;
  W[2] += -wf.top_fx / s.Lx;
  W[3] += wf.bottom_fx / s.Lx;
  W[4] += s.top_vx;
  W[5] += s.bottom_vx;
  W[6] += top_z;
  ++count_[block];
  ++samples_;
  if (series_on_) {
    double bottom_z = 0;
    for (std::size_t p = s.n_free; p < s.n_free + s.n_bottom; ++p) bottom_z += s.z[p];
    if (s.n_bottom > 0) bottom_z /= static_cast<double>(s.n_bottom);
    const double row[kSeries] = {static_cast<double>(s.step),
                                 -wf.top_fx / s.Lx,
                                 wf.top_fz / s.Lx,
                                 wf.bottom_fx / s.Lx,
                                 -wf.bottom_fz / s.Lx,
                                 top_z,
                                 bottom_z};
    series_.insert(series_.end(), row, row + kSeries);
  }
}

Profiles ProfileAccumulator::result() const {
  Profiles out;
  out.samples = samples_;
  const std::size_t nb = nbins_;
  const std::size_t B = static_cast<std::size_t>(blocks_);
  std::vector<double> v(B);
  auto stat = [&](auto f) {
    for (std::size_t b = 0; b < B; ++b)
      v[b] = count_[b] > 0 ? f(b) : std::numeric_limits<double>::quiet_NaN();
    return block_stats(v);
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (std::size_t k = 0; k < nb; ++k) {
    out.z.push_back(z_lo_ + (static_cast<double>(k) + 0.5) * bin_);
    auto q = [&](std::size_t b, std::size_t i) { return sums_[(b * nb + k) * kQ + i]; };
    auto n = [&](std::size_t b) { return static_cast<double>(count_[b]); };
    // phi needs the slab area, which is the same for all samples: L_x enters through A below.
    out.phi.push_back(stat([&](std::size_t b) { return q(b, 0) / (area_ * n(b)); }));
    out.u_x.push_back(stat([&](std::size_t b) { return q(b, 0) > 0 ? q(b, 1) / q(b, 0) : nan; }));
    out.sigma_xx.push_back(stat([&](std::size_t b) { return (q(b, 2) + q(b, 5)) / n(b); }));
    out.sigma_zz.push_back(stat([&](std::size_t b) { return (q(b, 3) + q(b, 6)) / n(b); }));
    out.sigma_xz.push_back(stat([&](std::size_t b) { return (q(b, 4) + q(b, 7)) / n(b); }));
  }
  auto wall = [&](std::size_t i) {
    return stat([&](std::size_t b) { return wall_[b * kW + i] / static_cast<double>(count_[b]); });
  };
  out.top_normal = wall(0);
  out.bottom_normal = wall(1);
  out.top_shear = wall(2);
  out.bottom_shear = wall(3);
  out.top_vx = wall(4);
  out.bottom_vx = wall(5);
  out.top_z = wall(6);
  return out;
}

std::vector<std::vector<double>> ProfileAccumulator::block_u_x() const {
  std::vector<std::vector<double>> out(static_cast<std::size_t>(blocks_));
  for (std::size_t b = 0; b < out.size(); ++b)
    for (std::size_t k = 0; k < nbins_; ++k) {
      const double a = sums_[(b * nbins_ + k) * kQ], av = sums_[(b * nbins_ + k) * kQ + 1];
      out[b].push_back(a > 0 ? av / a : std::numeric_limits<double>::quiet_NaN());
    }
  return out;
}

std::vector<std::vector<double>> ProfileAccumulator::block_stress(bool shear) const {
  std::vector<std::vector<double>> out(static_cast<std::size_t>(blocks_));
  const std::size_t kin = shear ? 4 : 3, con = shear ? 7 : 6;  // as result()
  for (std::size_t b = 0; b < out.size(); ++b)
    for (std::size_t k = 0; k < nbins_; ++k) {
      const double* q = &sums_[(b * nbins_ + k) * kQ];
      out[b].push_back(count_[b] > 0 ? (q[kin] + q[con]) / static_cast<double>(count_[b])
                                     : std::numeric_limits<double>::quiet_NaN());
    }
  return out;
}

std::vector<double> ProfileAccumulator::serialize() const {
  std::vector<double> d{z_lo_,
                        bin_,
                        static_cast<double>(nbins_),
                        static_cast<double>(blocks_),
                        static_cast<double>(total_),
                        static_cast<double>(samples_),
                        area_};
  d.insert(d.end(), sums_.begin(), sums_.end());
  d.insert(d.end(), wall_.begin(), wall_.end());
  for (auto c : count_) d.push_back(static_cast<double>(c));
  // The wall series only when kept (a flag, then the rows), so that checkpoints without it are
  // as before.
  if (series_on_) {
    d.push_back(1.0);
    d.insert(d.end(), series_.begin(), series_.end());
  }
  return d;
}

ProfileAccumulator ProfileAccumulator::deserialize(const std::vector<double>& d) {
  ProfileAccumulator a;
  if (d.size() < 7) return a;
  a.z_lo_ = d[0];
  a.bin_ = d[1];
  a.nbins_ = static_cast<std::size_t>(d[2]);
  a.blocks_ = static_cast<int>(d[3]);
  a.total_ = static_cast<std::uint64_t>(d[4]);
  a.samples_ = static_cast<std::uint64_t>(d[5]);
  a.area_ = d[6];
  const std::size_t ns = static_cast<std::size_t>(a.blocks_) * a.nbins_ * kQ;
  const std::size_t nw = static_cast<std::size_t>(a.blocks_) * kW;
  std::size_t o = 7;
  a.sums_.assign(d.begin() + static_cast<std::ptrdiff_t>(o), d.begin() + static_cast<std::ptrdiff_t>(o + ns));
  o += ns;
  a.wall_.assign(d.begin() + static_cast<std::ptrdiff_t>(o), d.begin() + static_cast<std::ptrdiff_t>(o + nw));
  o += nw;
  for (int b = 0; b < a.blocks_; ++b)
    a.count_.push_back(static_cast<std::uint64_t>(d[o + static_cast<std::size_t>(b)]));
  o += static_cast<std::size_t>(a.blocks_);
  if (d.size() > o) {
    a.series_on_ = true;
    a.series_.assign(d.begin() + static_cast<std::ptrdiff_t>(o + 1), d.end());
  }
  return a;
}

}  // namespace nlrheo::dem
