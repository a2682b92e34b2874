#include "nlrheo/core/trace.hpp"

#include <cstdio>
#include <string>
#include <utility>

namespace nlrheo {
namespace {
TraceSink& installed_sink() {
  static TraceSink sink;
  return sink;
}
}  // namespace

TraceSink set_trace_sink(TraceSink sink) { return std::exchange(installed_sink(), std::move(sink)); }

void trace_line(std::string_view line) {
  if (const TraceSink& sink = installed_sink()) {
    sink(line);
    return;
  }
  // One fwrite per line: lines of concurrent writers do not interleave mid-line.
  std::string text(line);
  text += '\n';
  std::fwrite(text.data(), 1, text.size(), stderr);
}

}  // namespace nlrheo
