#include "measure/plot_script.hpp"

#include <dlfcn.h>
#include <spawn.h>
#include <sys/wait.h>

#include <cerrno>
#include <cstdlib>
#include <filesystem>

#include "core/error.hpp"

extern char** environ;

namespace bvhlab {

namespace {

// The chart scripts: $BVHLAB_PLOT_SCRIPT, else the copy `make install` put beside the
// binary or the Python module that holds this code (PREFIX/share/bvhlab/plot, found
// from PREFIX/bin/bvhlab or PREFIX/lib/python3.X/dist-packages/bvhlab/_bvhlab*.so),
// else the source tree this was built from.
std::string plot_script_path() {
  if (const char* s = std::getenv("BVHLAB_PLOT_SCRIPT")) return s;
  Dl_info info{};
  if (::dladdr(reinterpret_cast<void*>(&plot_script_path), &info) != 0 && info.dli_fname) {
    std::error_code ec;
    const std::filesystem::path self = std::filesystem::canonical(info.dli_fname, ec);
    if (!ec) {
      const std::filesystem::path dir = self.parent_path();
      for (const std::filesystem::path& prefix : {dir.parent_path(), dir.parent_path().parent_path().parent_path().parent_path()}) {
        const std::filesystem::path p = prefix / "share/bvhlab/plot/plot.py";
        if (std::filesystem::exists(p, ec)) return p.string();
      }
    }
  }
  return BVHLAB_SOURCE_DIR "/plot/plot.py";
}

}  // namespace

int run_plot_script(const std::vector<std::string>& script_args) {
  const std::string script = plot_script_path();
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
