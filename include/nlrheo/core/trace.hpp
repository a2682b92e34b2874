#pragma once
/// Where the library's diagnostic lines go: the iteration traces a scene asks for with
/// `[solver] verbose = true` (Newton residuals, pseudo-time progress, compact6 corrections,
/// velocity-control steps). Library code never writes to a stream itself; it formats one line
/// and hands it to the sink the program installed. The default sink writes the line to stderr,
/// so standard output stays the command's result.
///
/// Under MPI the caller traces on its output rank only (solvers/solve2d.hpp: output_rank()).
#include <functional>
#include <string_view>
#include <utility>

#include <fmt/format.h>

namespace nlrheo {

/// Receives one line, without its newline.
using TraceSink = std::function<void(std::string_view line)>;

/// Installs `sink` for the whole process and returns the previous one (an empty sink restores
/// the default). Not thread-safe: install before solving.
TraceSink set_trace_sink(TraceSink sink);

/// Sends one line to the installed sink.
void trace_line(std::string_view line);

template <class... Args>
void trace(fmt::format_string<Args...> format, Args&&... args) {
  trace_line(fmt::format(format, std::forward<Args>(args)...));
}

}  // namespace nlrheo
