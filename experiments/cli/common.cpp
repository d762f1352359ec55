#include "experiments/cli/common.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

#include "core/error.hpp"
#include "core/executor.hpp"

namespace bvhlab::cli {
namespace fs = std::filesystem;

Command& Commands::add(const std::string& name, const std::string& help) {
  commands_.push_back({root_.add_subcommand(name, help), nullptr});
  return commands_.back();
}

void add_threads(CLI::App* app, unsigned& threads, const std::string& what) {
  app->add_option("--threads", threads, what + " (0 = default: all cores; at most " + std::to_string(kMaxThreads) + ")")
      ->check(CLI::Range(0u, kMaxThreads));
}

void add_json(CLI::App* app, std::string& path, const std::string& what) {
  app->add_option("--json", path, "write " + what + " here ('-' = stdout)");
}

void add_quiet(CLI::App* app, bool& quiet, const std::string& what) { app->add_flag("--quiet", quiet, what); }

void check_output_file(const std::string& path, const std::string& option, bool allow_stdout) {
  if (path.empty() || (allow_stdout && path == "-")) return;
  std::error_code ec;
  if (fs::is_directory(path, ec))
    throw InputError(option + " " + path + ": is a directory; " + option + " names a file");
  fs::path dir = fs::path(path).parent_path();
  if (dir.empty()) dir = ".";
  if (!fs::is_directory(dir, ec)) throw InputError(option + " " + path + ": no directory " + dir.string());
  // Where access() says yes but writes fail (/proc, read-only mounts): create and
  // remove a scratch file beside the output, as the atomic write will.
  std::string probe = (dir / ".bvhlab-write-check-XXXXXX").string();
  const int fd = ::mkstemp(probe.data());
  if (fd < 0) throw InputError(option + " " + path + ": cannot write in " + dir.string() + " (" + std::strerror(errno) + ")");
  ::close(fd);
  ::unlink(probe.c_str());
}

void check_output_dir(const std::string& dir, const std::string& option) {
  std::error_code ec;
  if (dir.empty()) return;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
    throw InputError(option + " " + dir + ": exists and is not a directory; " + option + " names a directory");
}

}  // namespace bvhlab::cli
