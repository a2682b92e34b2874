#pragma once
/// Writing results so that nothing is lost or half-written.
///
/// Each file is written to a temporary name in the same folder and renamed into place, so a
/// reader sees either the old file or the complete new one. Output folders are created only
/// after a scene has been validated.
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

namespace nlrheo::io {

/// Writes `content` to `path` atomically (temporary file + fsync + rename). ExternalError on failure.
void write_file_atomic(const std::filesystem::path& path, std::string_view content);

/// InputError (bad input, exit 2) when `dir` cannot be an output folder because it, or a folder
/// it would be made in, exists and is not a folder: `-o profile.csv` names a file.
void check_output_folder(const std::filesystem::path& dir);

/// Creates `dir` (and parents) if needed: check_output_folder's InputError, else ExternalError
/// naming the folder if that fails.
void ensure_directory(const std::filesystem::path& dir);

/// JSON text with a trailing newline; non-finite numbers become null (JSON has no NaN).
std::string to_json_text(const nlohmann::json& j);

/// A CSV table of named double columns, written in round-trip precision (%.17g). The text starts
/// with its header line: no comment lines (their content belongs in the JSON summary beside the
/// table; every column is described in docs/outputs.md).
struct CsvTable {
  std::vector<std::string> names;
  std::vector<std::vector<double>> columns;  // columns[k][row]

  void add(std::string name, std::vector<double> values);
  std::string to_text() const;
};

/// Reads a CSV table written by CsvTable (or any numeric CSV with a header row; '#' lines are
/// comments, as user-supplied files and files of earlier versions may have them). InputError naming the file, line and column on malformed content.
CsvTable read_csv(const std::filesystem::path& path);

}  // namespace nlrheo::io
