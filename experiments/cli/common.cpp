#include "experiments/cli/common.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <memory>
#include <utility>

#include "core/error.hpp"
#include "core/executor.hpp"
#include "experiments/option_ranges.hpp"

namespace bvhlab::cli {
namespace fs = std::filesystem;

Command& Commands::add(const std::string& name, const std::string& help) {
  commands_.push_back({root_.add_subcommand(name, help), nullptr});
  return commands_.back();
}

Command& Commands::add_with_scene(const std::string& name, const std::string& help, std::string& scene,
                                  const std::string& scene_help) {
  Command& cmd = add(name, help);
  cmd.app->add_option("SCENE", scene, scene_help)->required();
  return cmd;
}

void Commands::add_with_flag(const std::string& name, const std::string& help, const std::string& flag,
                             const std::string& flag_help, std::function<int(bool)> run) {
  Command& cmd = add(name, help);
  // Shared: the run function outlives this call and reads what CLI11 parsed.
  auto set = std::make_shared<bool>(false);
  cmd.app->add_flag(flag, *set, flag_help);
  cmd.run = [set, run = std::move(run)] { return run(*set); };
}

CLI::App* Commands::add_inputs_to_dir(const std::string& name, const std::string& help, const std::string& input_name,
                                 const std::string& input_help,
                                 std::function<int(const std::vector<std::string>&, const std::string&)> run) {
  Command& cmd = add(name, help);
  struct Paths {
    std::vector<std::string> inputs;
    std::string out;
  };
  auto p = std::make_shared<Paths>();
  cmd.app->add_option(input_name, p->inputs, input_help)->required();
  cmd.app->add_option("--out", p->out, "output directory")->required();
  cmd.run = [p, run = std::move(run)] {
    check_output_dir(p->out, "--out");
    return run(p->inputs, p->out);
  };
  return cmd.app;
}

void add_threads(CLI::App* app, unsigned& threads, const std::string& what) {
  app->add_option("--threads", threads, what + " (0 = default: all cores; at most " + std::to_string(kMaxThreads) + ")")
      ->check(range_check(kThreadsRange));
}

void add_json(CLI::App* app, std::string& path, const std::string& what) {
  app->add_option("--json", path, "write " + what + " here ('-' = stdout)");
}

void add_quiet(CLI::App* app, bool& quiet, const std::string& what) { app->add_flag("--quiet", quiet, what); }

namespace {

// Where access() says yes but writes fail (/proc, read-only mounts): create and remove
// a scratch file in `dir`, as an atomic write there will.
void probe_writable(const fs::path& dir, const std::string& option, const std::string& path) {
  std::string probe = (dir / ".bvhlab-write-check-XXXXXX").string();
  const int fd = ::mkstemp(probe.data());
  if (fd < 0) throw InputError(option + " " + path + ": cannot write in " + dir.string() + " (" + std::strerror(errno) + ")");
  ::close(fd);
  ::unlink(probe.c_str());
}

}  // namespace

void check_output_file(const std::string& path, const std::string& option, bool allow_stdout) {
  if (path.empty() || (allow_stdout && path == "-")) return;
  std::error_code ec;
  if (fs::is_directory(path, ec))
    throw InputError(option + " " + path + ": is a directory; " + option + " names a file");
  fs::path dir = fs::path(path).parent_path();
  if (dir.empty()) dir = ".";
  if (!fs::is_directory(dir, ec)) throw InputError(option + " " + path + ": no directory " + dir.string());
  probe_writable(dir, option, path);
}

void check_output_dir(const std::string& dir, const std::string& option) {
  std::error_code ec;
  if (dir.empty()) return;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
    throw InputError(option + " " + dir + ": exists and is not a directory; " + option + " names a directory");
  // A directory option is created with its missing parents (as `run --out` always
  // was), so what must hold now is that the nearest existing ancestor is a directory
  // this process can write in; nothing is created until the work is done.
  fs::path at = fs::absolute(fs::path(dir), ec);
  while (!fs::exists(at, ec) && at.has_parent_path() && at.parent_path() != at) at = at.parent_path();
  if (!fs::is_directory(at, ec))
    throw InputError(option + " " + dir + ": cannot be created, " + at.string() + " is not a directory");
  probe_writable(at, option, dir);
}

}  // namespace bvhlab::cli
