// DEM throughput on the paper's cell: particle-steps per second of the stepping loop.
//
// Sample runs:
//   build/benchmarks/dem_throughput                 # table on stdout
//   build/benchmarks/dem_throughput --out bench/    # also bench/packing.data (LAMMPS data file
//                                                   # of the same configuration) and
//                                                   # bench/lammps_params.txt, bench/dem_throughput.csv
//   benchmarks/run_dem_vs_lammps.sh                 # the same, side by side with LAMMPS
//
// Set-up (issue 3): ~2000 frictional grains (mu_p = 0.4), H + 2 Delta = 55 d, k_n/P = 1e4,
// dt = t_c/50, walls at +-U_w = 0.5, buffer forcing off (g = 0) and on (g = 0.5); 1 and 2
// threads. The packing is first compacted and sheared for t = 30 so that the measured steps see
// a dense, flowing packing. Each configuration runs from the same state; the best of 3 repeats
// is reported (the machine may be shared). Particles = free + wall grains, as LAMMPS counts atoms.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include <time.h>

#include <fmt/format.h>

#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/dem/lammps_data.hpp"
#include "nlrheo/dem/shear_cell.hpp"
#include "nlrheo/dem/system.hpp"
#include "nlrheo/io/output.hpp"

using namespace nlrheo;
using namespace nlrheo::dem;

namespace {
const char* kScene = R"(
[dem]
N = 2000
mu_p = 0.4
e = 0.9
kn_over_P = 1e4
n_c = 50
seed = 7
[cell]
H = 45
Delta = 5
[walls]
U_w = 0.5
P_w = 1
[buffer]
g = 0
)";

constexpr double kForcingG = 0.5;  // buffer forcing of the forcing-on runs

double cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

struct Rate {
  double wall, cpu;
  std::vector<System::PhaseTimes> per_step;  // of the best repetition, seconds per step
};

// Best of 3 by wall clock; with one thread also the rate by process CPU time, which a busy
// machine (other jobs taking the core for a while) does not distort.
Rate rate(const State& s0, const ContactParams& c, const Drive& d, int threads, std::uint64_t steps) {
  Rate best{0, 0, {}};
  for (int rep = 0; rep < 3; ++rep) {
    System sys(s0, c, d, threads);
    sys.advance(200);  // warm caches and the thread team
    const auto before = sys.phase_times();
    const double c0 = cpu_seconds();
    const auto t0 = std::chrono::steady_clock::now();
    sys.advance(steps);
    const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double cpu = cpu_seconds() - c0;
    const double work = static_cast<double>(s0.size()) * static_cast<double>(steps);
    if (work / sec > best.wall) {
      const auto after = sys.phase_times();
      best.per_step.clear();
      const double ns = static_cast<double>(steps);
      for (std::size_t t = 0; t < after.size(); ++t)
        best.per_step.push_back({(after[t].pairs - before[t].pairs) / ns, (after[t].end - before[t].end) / ns,
                                 (after[t].rebuild - before[t].rebuild) / ns,
                                 (after[t].total - before[t].total) / ns});
    }
    best.wall = std::max(best.wall, work / sec);
    best.cpu = std::max(best.cpu, work / cpu);
  }
  return best;
}
}  // namespace

int main(int argc, char** argv) {
  std::filesystem::path out;
  std::uint64_t steps = 20000;
  for (int a = 1; a < argc; ++a) {
    if (!std::strcmp(argv[a], "--out") && a + 1 < argc) out = argv[++a];
    else if (!std::strcmp(argv[a], "--steps") && a + 1 < argc) steps = std::stoull(argv[++a]);
  }
  ParamReader p = ParamReader::from_string(kScene, "<dem_throughput>");
  const ShearCellScene sc = read_shear_cell_scene(p, ".");
  const ContactParams c = contact_params(sc);
  Drive d = drive(sc);
  State s0;
  {
    System prep(prepare_packing(sc), c, d, 2);
    prep.advance(static_cast<std::uint64_t>(30.0 / prep.dt()));
    s0 = prep.state();
    std::printf("# cell: %zu free + %zu wall grains, L_x = %.3f, dt = %.6g (t_c/%g), prepared to t = 30\n",
                s0.n_free, s0.n_bottom + s0.n_top, s0.Lx, prep.dt(), c.n_c);
    if (!out.empty()) {
      io::ensure_directory(out);
      io::write_file_atomic(out / "packing.data", lammps_data_text(s0, "nlrheo dem_throughput packing"));
      // Parameters for the LAMMPS peer: same k_n, k_t, dt; LAMMPS gamma_n is per unit
      // effective mass, ours depends on the pair: take the pair of two mean grains (d = 1).
      const double m_eff = 0.5 * disk_mass(0.5);
      const double gamma_n = 2 * damping_ratio(c.e) * std::sqrt(c.kn / m_eff);
      // g and z_c: the buffer forcing of the forcing-on runs (LAMMPS y is our z).
      const std::string params = fmt::format(
          "kn {:.17g}\nkt {:.17g}\ngamma_n {:.17g}\nmu {:.17g}\ndt {:.17g}\nU_w {:.17g}\n"
          "g {:.17g}\nz_c {:.17g}\n",
          c.kn, 0.5 * c.kn, gamma_n, c.mu_p, prep.dt(), sc.U_w, kForcingG, d.z_c);
      io::write_file_atomic(out / "lammps_params.txt", params);
    }
  }
  std::printf("# kernel instruction set: %s (of", kernel_isa().c_str());
  for (const auto& isa : kernel_isas()) std::printf(" %s", isa.c_str());
  std::printf(")\n");
  std::printf("%-10s %-8s %18s %22s\n", "forcing", "threads", "particle-steps/s", "(per CPU-second)");
  std::string csv = "g,threads,particle_steps_per_second,per_cpu_second\n";
  double r[2][2];
  for (int f = 0; f < 2; ++f) {
    d.g = f == 0 ? 0.0 : kForcingG;
    for (int t = 0; t < 2; ++t) {
      const Rate q = rate(s0, c, d, t + 1, steps);
      r[f][t] = q.wall;
      std::printf("%-10s %-8d %18.4g %22.4g\n", f == 0 ? "off" : "g=0.5", t + 1, q.wall, q.cpu);
      // Where each thread's time per step goes (of the fastest repetition): what a second
      // thread saves and what the meeting points and serial parts cost.
      for (std::size_t u = 0; u < q.per_step.size(); ++u) {
        const auto& pt = q.per_step[u];
        std::printf(
            "#   thread %zu, us per step: pairs %.2f  end %.2f  rebuild %.2f  waiting %.2f  (loop %.2f)\n", u,
            1e6 * pt.pairs, 1e6 * pt.end, 1e6 * pt.rebuild, 1e6 * (pt.total - pt.pairs - pt.end - pt.rebuild),
            1e6 * pt.total);
      }
      csv += fmt::format("{},{},{:.6g},{:.6g}\n", d.g, t + 1, q.wall, q.cpu);
    }
  }
  std::printf("# speed-up 2 threads / 1 thread: forcing off %.2f, on %.2f\n", r[0][1] / r[0][0],
              r[1][1] / r[1][0]);
  if (!out.empty()) io::write_file_atomic(out / "dem_throughput.csv", csv);
  return 0;
}
