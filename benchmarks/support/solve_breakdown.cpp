// See solve_breakdown.hpp.
#include "solve_breakdown.hpp"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <stdexcept>

#include "nlrheo/solvers/newton1d.hpp"
#include "nlrheo/solvers/solve1d.hpp"
#include "nlrheo/solvers/tridiagonal.hpp"
#include "timing.hpp"

namespace nlrheo::bench {

// Where the time of a cold solve goes, from the public pieces Solver1D is made of.
Breakdown breakdown(const Scene& scene, const std::string& scheme, double budget) {
  Breakdown b;
  b.scheme = scheme;
  b.n = scene.n;
  auto timed = [&](auto&& f) {
    auto samples = repeat(
        [&]() {
          const auto a = Clock::now();
          f();
          return seconds_since(a);
        },
        budget / 6, 5, 401);
    return median(samples);
  };
  b.construct = timed([&]() { Solver1D s(scene); });
  Solver1D solver(scene);
  std::vector<double> guess;
  b.guess = timed([&]() { guess = solver.initial_guess(); });
  const NewtonOptions nopt{scene.solver.tolerance, scene.solver.max_iterations, false};
  b.newton_ctor = timed([&]() { Newton1D nw(solver.discretization(), nopt); });
  b.newton_solve = timed([&]() {
                     Newton1D nw(solver.discretization(), nopt);
                     std::vector<double> s = guess;
                     b.iterations = nw.solve(s).iterations;
                   }) -
                   b.newton_ctor;
  const auto& disc = solver.discretization();
  std::vector<double> R(guess.size()), work(guess.size());
  Tridiagonal J(guess.size());
  b.residual = timed([&]() { disc.residual(guess, R); });
  b.jacobian = timed([&]() { disc.jacobian(guess, J); });
  disc.jacobian(guess, J);
  disc.residual(guess, R);
  std::vector<double> x;
  b.tridiagonal_solve = timed([&]() {
    x = R;
    if (!solve_tridiagonal(J, x.data(), x.data(), work.data()))
      throw std::runtime_error("breakdown: zero pivot");
  });
  return b;
}

void report_breakdowns(const std::vector<Breakdown>& parts, const std::filesystem::path& out) {
  std::printf(
      "\nwhere a cold solve's time goes (medians, microseconds; 'bare' = iterations x (residual + "
      "Jacobian + Thomas solve) + one residual):\n");
  std::printf("%-12s %7s %4s %10s %10s %10s %10s %10s %10s %10s %10s %9s\n", "scheme", "n", "it", "Solver1D",
              "guess", "Newton1D", "SNESSolve", "residual", "Jacobian", "Thomas", "bare", "ns/pt/it");
  for (const Breakdown& b : parts) {
    const double bare = b.iterations * (b.residual + b.jacobian + b.tridiagonal_solve) + b.residual;
    std::printf("%-12s %7ld %4d %10.1f %10.1f %10.1f %10.1f %10.2f %10.2f %10.2f %10.1f %9.0f\n",
                b.scheme.c_str(), b.n, b.iterations, 1e6 * b.construct, 1e6 * b.guess, 1e6 * b.newton_ctor,
                1e6 * b.newton_solve, 1e6 * b.residual, 1e6 * b.jacobian, 1e6 * b.tridiagonal_solve,
                1e6 * bare, 1e9 * b.newton_solve / (static_cast<double>(b.n) * std::max(b.iterations, 1)));
  }
  {
    std::ofstream f(out / "accuracy_cost_breakdown.csv");
    f << "scheme,n,newton_iterations,t_solver1d_construct_s,t_initial_guess_s,t_newton1d_construct_s,"
         "t_newton_solve_s,t_residual_s,t_jacobian_s,t_thomas_s\n";
    char buf[512];
    for (const Breakdown& b : parts) {
      std::snprintf(buf, sizeof buf, "%s,%ld,%d,%.4e,%.4e,%.4e,%.4e,%.4e,%.4e,%.4e\n", b.scheme.c_str(), b.n,
                    b.iterations, b.construct, b.guess, b.newton_ctor, b.newton_solve, b.residual, b.jacobian,
                    b.tridiagonal_solve);
      f << buf;
    }
  }
}

}  // namespace nlrheo::bench
