#pragma once
/// PNG plots through matplotlib.
///
/// The plotting scripts live in `src/io/plots/*.py` and are embedded in the program at build
/// time, so an installed binary needs no source tree. They run with Debian's `/usr/bin/python3`
/// (override with NLRHEO_PYTHON) and the Agg backend. A plot that cannot be made is a warning,
/// never a failed run: the numbers in CSV/JSON are the result, the picture is a view of it.
#include <string>
#include <vector>

namespace nlrheo::io {

struct PlotResult {
  bool ok = false;
  std::string message;  ///< why not, when !ok
};

/// Runs embedded script `name` (e.g. "profile") with the given arguments.
PlotResult run_plot(const std::string& name, const std::vector<std::string>& args);

}  // namespace nlrheo::io
