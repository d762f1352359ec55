#include "measure/plot_script.hpp"

#include <spawn.h>
#include <sys/wait.h>

#include <cerrno>
#include <cstdlib>
#include <filesystem>

#include "core/error.hpp"

extern char** environ;

namespace bvhlab {

int run_plot_script(const std::vector<std::string>& script_args) {
  std::string script = BVHLAB_SOURCE_DIR "/plot/plot.py";
  if (const char* s = std::getenv("BVHLAB_PLOT_SCRIPT")) script = s;
  if (!std::filesystem::exists(script)) throw InputError(script + ": plot script not found (set BVHLAB_PLOT_SCRIPT)");
  std::string python = "/usr/bin/python3";
  if (const char* p = std::getenv("BVHLAB_PYTHON")) python = p;
  std::vector<std::string> args = {python, script};
  args.insert(args.end(), script_args.begin(), script_args.end());
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid;
  if (posix_spawn(&pid, python.c_str(), nullptr, nullptr, argv.data(), environ) != 0)
    throw InputError(python + ": cannot start (is python3-matplotlib installed? run scripts/setup.sh)");
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (!WIFEXITED(status)) throw RunFailed("plot script was killed");
  return WEXITSTATUS(status);
}

}  // namespace bvhlab
