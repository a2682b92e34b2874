#pragma once
/// The 2D solve of a `field2d` scene, start to end (issue 5).
///
///   nu = 0                      local rheology, I = I_loc(Y(x, z)), algebraic
///   no fixed side, Y <= 1       "static": the lowest eigenvalue of -nu Laplacian + (1 - Y) is
///   everywhere                  >= 0, so I = 0 is the only solution (a result, not a failure)
///   otherwise                   Newton (PETSc SNES, 2D DMDA, GMRES + GAMG by default) from a
///                               guess: ln I_loc where Y > 1 and the side values, continued into
///                               creeping regions with the local decay rate sqrt((1 - Y)/nu);
///                               on failure, pseudo-time (SUNDIALS CVODE) then Newton again.
///
/// rheology.model = "ngf": one sparse linear solve of the fluidity equation instead (ngf2d.hpp).
///
/// Then I = e^s, gamma_dot = I sqrt(P/rho)/d and, for anti-plane scenes, u_y(x, z): the
/// least-squares potential of grad u_y = gamma_dot (cos theta, sin theta), theta the direction
/// of the shear stress (a Poisson solve on the same DMDA; `velocity_mismatch` reports how far the
/// field is from a gradient, 0 for an exact anti-plane flow).
///
/// Everything is collective over PETSC_COMM_WORLD: call on every rank (`mpirun -n N` runs
/// unchanged); results are gathered on every rank and written by rank 0.
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "nlrheo/io/output.hpp"
#include "nlrheo/scene/scene2d.hpp"
#include "nlrheo/solvers/newton2d.hpp"

namespace nlrheo {
class ParamReader;

enum class Status2D { Flowing, Static, Failed };
const char* to_string(Status2D s);

struct Solution2D {
  const StressField2D* field = nullptr;  ///< the scene's field (the scene outlives the solution)
  std::vector<double> s;                 ///< ln I (full grid, index j * n_x + i; empty unless solved)
  std::vector<double> I, gamma_dot, u;   ///< u: anti-plane velocity u_y (empty otherwise)
  std::vector<double> g;                 ///< NGF's fluidity (ngf2d.hpp; empty for the gradient law)
  double velocity_mismatch = 0;          ///< rms |grad u - gamma_dot e_theta| / rms |gamma_dot|
  Status2D status = Status2D::Failed;
  std::string method;  ///< "local", "static", "newton", "grid_sequence+newton", "pseudo_time+newton"
  std::string message;
  Newton2DResult newton;
  PseudoTime2DResult pseudo_time;
  bool used_pseudo_time = false;
  /// One coarse grid of the sequence (solver.grid_sequence), coarsest first.
  struct Level {
    int n_x = 0, n_z = 0, newton_iterations = 0, krylov_iterations = 0;
    bool converged = false;
    double seconds = 0;
  };
  std::vector<Level> levels;  ///< empty when the fine grid was solved from the built-in guess
  int ranks = 1;
  double seconds = 0;  ///< wall time of the solve (set-up included)
};

/// The fine grid's PETSc objects (DMDA, SNES, Jacobian matrix, KSP and multigrid hierarchy with
/// its interpolations, the velocity's Poisson solver) kept from one solve_scene2d call to the
/// next, e.g. across a sweep's values (docs/numerics.md#solver-context): a solve given a context
/// reuses them when the grid, the communicator and the solver options are those of the last
/// solve, and builds new ones otherwise. Results are bit-identical to solves without it
/// (Solver2DContext.* tests). Opaque: its state is made and destroyed by the PETSc module.
/// Collective like the solves: every rank passes its own context through the same calls. One
/// still alive when PETSc is finalised at exit is left to the process's end.
class Solver2DContext {
 public:
  struct State;  ///< the PETSc module's (solvers/solve2d.cpp)
  Solver2DContext() = default;
  ~Solver2DContext();
  Solver2DContext(const Solver2DContext&) = delete;
  Solver2DContext& operator=(const Solver2DContext&) = delete;

  /// The kept objects; nullptr until a solve keeps some. Only solve_scene2d uses it.
  State*& state() { return state_; }
  /// Solves that built the objects / reused them (tests and benchmarks read these).
  int built = 0, reused = 0;

 private:
  State* state_ = nullptr;
};

/// Solves `scene` (collective). `on_world = false` solves on this rank alone (tests compare).
/// `start` (ln I on the full grid, e.g. a sweep's previous value) makes Newton start there
/// instead of the grid sequence; method "warm+newton", or the cold path if that fails.
/// `context`: keep the fine grid's PETSc objects there for the next call (see Solver2DContext).
Solution2D solve_scene2d(const Scene2D& scene, bool on_world = true,
                         const std::vector<double>* start = nullptr, Solver2DContext* context = nullptr);

/// A continuation's start at parameter value v from the solutions s1 at v1 and s2 at v2 (the
/// last): the secant through them, s2 + (v - v2)/(v2 - v1) (s2 - s1). Its error is second order
/// in the step where s2's alone is first order; s2 when the sizes differ or v1 = v2.
std::vector<double> secant_start(const std::vector<double>& s1, double v1, const std::vector<double>& s2,
                                 double v2, double v);

/// The initial guess described above (full grid).
std::vector<double> initial_guess2d(const Scene2D& scene);
/// The same guess for `field` (a coarse grid of the scene's, or the scene's own).
std::vector<double> initial_guess2d(const Rheology& rheology, const StressField2D& field);

/// Columns x, z, P, Y, I, gamma_dot [, u] [, g] (one row per node, x fastest; g under NGF).
io::CsvTable field_table(const Solution2D& sol);
/// VTK XML RectilinearGrid (.vtr, raw appended Float64) with point fields I, gamma_dot, Y, P [, u] [, g];
/// VTK's y axis is our z.
std::string field_vtr(const Solution2D& sol);
/// status, solver diagnostics, ranges of the fields, the resolved scene, version, git revision.
nlohmann::json summary2d_json(const Scene2D& scene, const nlohmann::json& resolved, const Solution2D& sol);

/// True on the rank that writes outputs (rank 0 of PETSc's world; initialises PETSc if needed).
bool output_rank();

/// Where the PETSc module (the 2D solvers and MPI, docs/architecture.md#petsc-module) would be
/// opened from, without opening it; empty when it is nowhere it is looked for.
std::string petsc_module_path();

/// For the program's main: when a scene first needs the PETSc module, the process starts itself
/// again (same argv) with glibc's malloc tuned for it (huge pages, no trimming), unless the
/// environment already sets that or NLRHEO_MALLOC_TUNING=0 (docs/numerics.md#huge-pages).
void allow_restart_with_malloc_tuning(char** argv);

}  // namespace nlrheo
