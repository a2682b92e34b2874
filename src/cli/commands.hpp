#pragma once
// The subcommands of the nlrheo program. Each file src/cli/<name>_command.cpp defines one
// `add_<name>_command`, which declares its options on `app` and returns what to run when it is
// chosen. main.cpp maps exceptions to exit codes (InputError 2, NumericalError 3) in one place.
#include <functional>
#include <memory>

#include <CLI/CLI.hpp>

namespace nlrheo::cli {

struct Subcommand {
  CLI::App* app = nullptr;
  std::function<int()> run;  // returns the exit code
};

Subcommand add_solve_command(CLI::App& app);
Subcommand add_dem_command(CLI::App& app);
Subcommand add_sweep_command(CLI::App& app);
Subcommand add_calibrate_command(CLI::App& app);
Subcommand add_pipeline_command(CLI::App& app);
Subcommand add_threshold_command(CLI::App& app);
Subcommand add_predict_command(CLI::App& app);

/// Prints "nlrheo: warning: ..." on stderr.
void warn(const std::string& message);

}  // namespace nlrheo::cli
