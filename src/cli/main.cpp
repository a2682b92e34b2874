// nlrheo: non-local rheology of dense granular flows (Bouzid et al., PRL 111, 238301, 2013).
//
// Sample runs:
//   nlrheo solve data/scenes/shear_cell_frictional.toml -o out/
//   nlrheo solve data/scenes/slab.toml --set slab.Y=1.1 -o out/
//   nlrheo sweep data/scenes/shear_cell_frictional.toml --param cell.Y_b --from 0.5 --to 2 --steps 301 -o sweep/
//   nlrheo dem data/scenes/dem_shear_cell_frictional.toml -o run/
//   nlrheo calibrate run_*/ -o calib/
//   nlrheo threshold data/scenes/incline.toml --param incline.h   (h_stop by bisection)
//   nlrheo predict calib/rheology.toml run_*/ -o predicted/
//   nlrheo pipeline -o pipeline/          (the embedded default campaign: DEM -> calibrate -> predict -> report)
#include <iostream>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "commands.hpp"
#include "nlrheo/core/error.hpp"
#include "nlrheo/core/version.hpp"
#include "nlrheo/solvers/solve2d.hpp"

namespace nlrheo::cli {
void warn(const std::string& message) { std::cerr << "nlrheo: warning: " << message << "\n"; }
}  // namespace nlrheo::cli

int main(int argc, char** argv) {
  using namespace nlrheo;
  CLI::App app{"nlrheo: non-local rheology of dense granular flows (Bouzid et al. 2013)"};
  // The second line says where the 2D solvers would come from (opened only when a scene needs them).
  app.set_version_flag("--version", [] {
    const std::string module = petsc_module_path();
    return fmt::format("nlrheo {} ({})\nPETSc module (2D solvers, MPI): {}", kVersion, kGitRevision,
                       module.empty() ? "not found" : module);
  });
  app.require_subcommand(1);

  std::vector<cli::Subcommand> commands{cli::add_solve_command(app),    cli::add_sweep_command(app),
                                        cli::add_dem_command(app),      cli::add_calibrate_command(app),
                                        cli::add_pipeline_command(app), cli::add_threshold_command(app),
                                        cli::add_predict_command(app)};

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // Help and version exit 0; a usage error is bad input: one line, exit 2, as everywhere.
    if (e.get_exit_code() == 0) return app.exit(e);
    std::cerr << "nlrheo: error: " << e.what() << " (run with --help)\n";
    return kExitInput;
  }

  // solve and sweep open the PETSc module at their first 2D solve, before any work that a restart
  // would repeat; the others (a pipeline's DEM first, say) do not restart.
  if (app.got_subcommand("solve") || app.got_subcommand("sweep")) allow_restart_with_malloc_tuning(argv);
  try {
    for (auto& c : commands)
      if (c.app->parsed()) return c.run();
  } catch (const InputError& e) {
    std::cerr << "nlrheo: error: " << e.what() << "\n";
    return kExitInput;
  } catch (const Error& e) {
    std::cerr << "nlrheo: failed: " << e.what() << "\n";
    return kExitNumerical;
  } catch (const std::exception& e) {
    std::cerr << "nlrheo: internal error: " << e.what() << "\n";
    return kExitNumerical;
  }
  return kExitInput;
}
