#include "nlrheo/dem/lammps_data.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include <fmt/format.h>

#include "nlrheo/core/error.hpp"

namespace nlrheo::dem {

std::string lammps_data_text(const State& s, const std::string& title) {
  double zlo = 0, zhi = 0;
  if (s.size() > 0) {
    zlo = *std::min_element(s.z.begin(), s.z.end()) - 1.0;
    zhi = *std::max_element(s.z.begin(), s.z.end()) + 1.0;
  }
  std::string out = fmt::format("{}\n\n{} atoms\n3 atom types\n\n", title, s.size());
  out += fmt::format("0 {:.17g} xlo xhi\n{:.17g} {:.17g} ylo yhi\n-0.5 0.5 zlo zhi\n\n", s.Lx, zlo, zhi);
  out += "Atoms # sphere\n\n";
  for (std::size_t p = 0; p < s.size(); ++p) {
    double x = std::fmod(s.x[p], s.Lx);
    if (x < 0) x += s.Lx;
    // LAMMPS (checked with the Debian 2022 build) takes mass = density * pi d^3/6 even in 2D;
    // density 1.5/d makes that pi d^2/4, the disk mass at rho = 1.
    const double d = 2 * s.r[p];
    out += fmt::format("{} {} {:.17g} {:.17g} {:.17g} {:.17g} 0\n", p + 1, static_cast<int>(s.type[p]), d,
                       1.5 / d, x, s.z[p]);
  }
  out += "\nVelocities\n\n";
  for (std::size_t p = 0; p < s.size(); ++p)
    out += fmt::format("{} {:.17g} {:.17g} 0 0 0 {:.17g}\n", p + 1, s.vx[p], s.vz[p], s.w[p]);
  return out;
}

State read_lammps_data(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw InputError(fmt::format("init.lammps_data = \"{}\": cannot open file", path.string()));
  auto bad = [&](std::size_t line, const std::string& why) {
    return InputError(fmt::format("{}:{}: {}", path.string(), line, why));
  };
  struct Atom {
    long id;
    int type;
    double d, x, z, vx = 0, vz = 0, w = 0;
  };
  std::map<long, Atom> atoms;
  long n_atoms = -1;
  double xlo = 0, xhi = 0;
  bool have_x = false;
  std::string line, section;
  std::size_t ln = 0;
  // The first line is a title.
  std::getline(in, line);
  ++ln;
  while (std::getline(in, line)) {
    ++ln;
    const auto hash = line.find('#');
    std::string body = hash == std::string::npos ? line : line.substr(0, hash);
    std::istringstream ss(body);
    std::string first;
    if (!(ss >> first)) continue;
    if (first == "Atoms" || first == "Velocities" || first == "Masses" || first == "Bonds" ||
        first == "Pair" || first == "Ellipsoids") {
      section = first;
      if (section != "Atoms" && section != "Velocities")
        throw bad(ln, fmt::format("section '{}' is not supported (atom_style sphere only)", first));
      continue;
    }
    if (section.empty()) {
      if (body.find("atoms") != std::string::npos) n_atoms = std::stol(first);
      if (body.find("xlo xhi") != std::string::npos) {
        std::istringstream hs(body);
        hs >> xlo >> xhi;
        have_x = true;
      }
      continue;
    }
    std::istringstream vs(body);
    if (section == "Atoms") {
      Atom a{};
      double density = 0, z3 = 0;
      if (!(vs >> a.id >> a.type >> a.d >> density >> a.x >> a.z >> z3))
        throw bad(ln, "expected 'id type diameter density x y z'");
      if (a.type < 1 || a.type > 3) throw bad(ln, fmt::format("atom type {} is not 1, 2 or 3", a.type));
      if (!(a.d > 0)) throw bad(ln, "diameter must be > 0");
      // Either convention must give the disk mass at rho = 1: 3D-volume (density 1.5/d, what
      // lammps_data_text writes) or per-area (density 1).
      const bool volume_form = std::fabs(density * a.d / 1.5 - 1.0) < 1e-9;
      const bool area_form = std::fabs(density - 1.0) < 1e-9;
      if (!volume_form && !area_form)
        throw bad(ln, fmt::format("density {} gives a mass other than rho pi r^2 with rho = 1 "
                                  "(expected 1.5/diameter = {}, or 1)",
                                  density, 1.5 / a.d));
      if (!atoms.emplace(a.id, a).second) throw bad(ln, fmt::format("duplicate atom id {}", a.id));
    } else {
      long id;
      double vx, vy, vz, wx, wy, wz;
      if (!(vs >> id >> vx >> vy >> vz >> wx >> wy >> wz)) throw bad(ln, "expected 'id vx vy vz wx wy wz'");
      auto it = atoms.find(id);
      if (it == atoms.end()) throw bad(ln, fmt::format("velocity for unknown atom id {}", id));
      it->second.vx = vx;
      it->second.vz = vy;
      it->second.w = wz;
    }
  }
  if (!have_x) throw bad(ln, "no 'xlo xhi' line");
  if (n_atoms >= 0 && static_cast<long>(atoms.size()) != n_atoms)
    throw bad(ln, fmt::format("header says {} atoms, found {}", n_atoms, atoms.size()));
  State s;
  s.Lx = xhi - xlo;
  if (!(s.Lx > 0)) throw bad(ln, "xhi must be > xlo");
  for (int type = 1; type <= 3; ++type)
    for (const auto& [id, a] : atoms) {
      if (a.type != type) continue;
      double x = std::fmod(a.x - xlo, s.Lx);
      if (x < 0) x += s.Lx;
      s.x.push_back(x);
      s.z.push_back(a.z);
      s.r.push_back(0.5 * a.d);
      s.vx.push_back(a.vx);
      s.vz.push_back(a.vz);
      s.w.push_back(a.w);
      s.type.push_back(static_cast<GrainType>(type));
      if (type == 1) ++s.n_free;
      if (type == 2) ++s.n_bottom;
      if (type == 3) ++s.n_top;
    }
  if (s.n_free == 0 || s.n_bottom == 0 || s.n_top == 0)
    throw bad(ln, "needs grains of all three types (1 free, 2 bottom wall, 3 top wall)");
  const std::size_t n = s.size();
  s.fx.assign(n, 0);
  s.fz.assign(n, 0);
  s.tq.assign(n, 0);
  return s;
}

}  // namespace nlrheo::dem
