// Independent tasks in forked processes (process_pool.hpp; docs/sweeps.md#parallel).
#include "process_pool.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>

#include <fmt/format.h>

#include "nlrheo/core/error.hpp"

namespace nlrheo::cli {

namespace fs = std::filesystem;

namespace {
std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// In the child: the task's text to <dir>/<k>.txt, or its error ("2 message" or "3 message") to
// <dir>/<k>.err; written whole, then renamed, so the parent never reads half a file.
[[noreturn]] void run_child(const fs::path& dir, std::size_t k,
                            const std::function<std::string(std::size_t)>& task) {
  int code = 0;
  std::string text, name = std::to_string(k) + ".txt";
  try {
    text = task(k);
  } catch (const InputError& e) {
    code = 2, text = e.what(), name = std::to_string(k) + ".err";
  } catch (const std::exception& e) {
    code = 3, text = e.what(), name = std::to_string(k) + ".err";
  }
  {
    std::ofstream out(dir / (name + ".part"), std::ios::binary);
    if (code != 0) out << code << ' ';
    out << text;
    if (!out) code = 3;
  }
  std::error_code ec;
  fs::rename(dir / (name + ".part"), dir / name, ec);
  // std::exit, not _exit: PETSc's finalisation and its session folder's removal run at exit.
  std::exit(code != 0 || ec ? 1 : 0);
}
}  // namespace

void check_jobs(int jobs) {
  if (jobs < 1) throw InputError(fmt::format("--jobs = {}: must be >= 1", jobs));
  if (jobs > 1 && std::getenv("OMPI_COMM_WORLD_SIZE") != nullptr)
    throw InputError(fmt::format("--jobs = {}: must be 1 under mpirun (an MPI rank cannot fork)", jobs));
}

std::vector<std::string> run_tasks(std::size_t n, int jobs,
                                   const std::function<std::string(std::size_t)>& task,
                                   const std::function<std::string(std::size_t)>& describe,
                                   const std::function<void(std::size_t, std::size_t)>& progress) {
  std::vector<std::string> texts(n);
  if (jobs <= 1 || n <= 1) {
    for (std::size_t k = 0; k < n; ++k) {
      texts[k] = task(k);
      if (progress) progress(k + 1, n);
    }
    return texts;
  }
  std::error_code ec;
  const fs::path dir = fs::temp_directory_path(ec) / fmt::format("nlrheo-jobs-{}", ::getpid());
  fs::remove_all(dir, ec);
  if (!fs::create_directories(dir, ec) || ec)
    throw SolverError(
        fmt::format("--jobs: cannot create the folder {} for the tasks' results", dir.string()));
  std::map<pid_t, std::size_t> running;
  auto stop_all = [&] {
    for (const auto& [pid, k] : running) ::kill(pid, SIGTERM);
    for (const auto& [pid, k] : running) ::waitpid(pid, nullptr, 0);
    running.clear();
    fs::remove_all(dir, ec);
  };
  std::size_t next = 0, done = 0;
  try {
    while (done < n) {
      while (next < n && static_cast<int>(running.size()) < jobs) {
        std::cout.flush(), std::cerr.flush(), std::fflush(nullptr);  // nothing buffered is printed twice
        const pid_t pid = ::fork();
        if (pid < 0) throw SolverError(fmt::format("--jobs: fork failed for {}", describe(next)));
        if (pid == 0) run_child(dir, next, task);
        running.emplace(pid, next++);
      }
      int status = 0;
      const pid_t pid = ::waitpid(-1, &status, 0);
      if (pid < 0) throw SolverError("--jobs: waitpid failed");
      const auto it = running.find(pid);
      if (it == running.end()) continue;  // not one of ours
      const std::size_t k = it->second;
      running.erase(it);
      const fs::path ok = dir / (std::to_string(k) + ".txt"), bad = dir / (std::to_string(k) + ".err");
      if (fs::exists(bad)) {
        const std::string e = slurp(bad);
        const std::string what = fmt::format("at {}: {}", describe(k), e.size() > 2 ? e.substr(2) : e);
        if (e.rfind("2 ", 0) == 0) throw InputError(what);
        throw SolverError(what);
      }
      if (!WIFEXITED(status) || WEXITSTATUS(status) != 0 || !fs::exists(ok))
        throw SolverError(fmt::format("at {}: its process ended without a result ({})", describe(k),
                                      WIFSIGNALED(status) ? fmt::format("signal {}", WTERMSIG(status))
                                                          : fmt::format("exit {}", WEXITSTATUS(status))));
      texts[k] = slurp(ok);
      ++done;
      if (progress) progress(done, n);
    }
  } catch (...) {
    stop_all();
    throw;
  }
  fs::remove_all(dir, ec);
  return texts;
}

}  // namespace nlrheo::cli
