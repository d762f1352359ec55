// `bvhlab plot FILE... --out DIR`: charts through experiments/plot.py, of one or more
// results.json, build/eval --json results or advise --json files, charted together.
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>

#include "builders/builder.hpp"
#include "core/error.hpp"
#include "experiments/cli/common.hpp"
#include "experiments/commands.hpp"
#include "experiments/report.hpp"

extern char** environ;

namespace bvhlab::cli {
namespace {

// Runs the script (BVHLAB_PLOT_SCRIPT overrides it) with BVHLAB_PYTHON or
// /usr/bin/python3; the script prints its own one-line error and exits 2 on bad input.
int run_plot_script(const std::vector<std::string>& inputs, const std::string& out_dir) {
  namespace fs = std::filesystem;
  for (const std::string& in : inputs)
    if (!fs::exists(in)) throw InputError(in + ": no such file");
  std::string script = BVHLAB_SOURCE_DIR "/experiments/plot.py";
  if (const char* s = std::getenv("BVHLAB_PLOT_SCRIPT")) script = s;
  if (!fs::exists(script)) throw InputError(script + ": plot script not found (set BVHLAB_PLOT_SCRIPT)");
  std::string python = "/usr/bin/python3";
  if (const char* p = std::getenv("BVHLAB_PYTHON")) python = p;
  // The stages' properties, from the one registry, so the script tests no names.
  char registry[] = "/tmp/bvhlab-registry-XXXXXX";
  const int fd = ::mkstemp(registry);
  if (fd < 0) throw InputError(std::string("cannot create a temporary file: ") + std::strerror(errno));
  const std::string text = Registry::instance().to_json().dump();
  const bool written = ::write(fd, text.data(), text.size()) == ssize_t(text.size());
  ::close(fd);
  struct Remove {
    const char* path;
    ~Remove() { ::unlink(path); }
  } remove{registry};
  if (!written) throw InputError(std::string("cannot write ") + registry);
  std::vector<std::string> args = {python, script};
  args.insert(args.end(), inputs.begin(), inputs.end());
  args.insert(args.end(), {"--out", out_dir, "--machine", cpu_name(), "--registry", registry});
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid;
  if (posix_spawn(&pid, python.c_str(), nullptr, nullptr, argv.data(), environ) != 0)
    throw InputError(python + ": cannot start (is python3-matplotlib installed? run scripts/setup.sh)");
  int status = 0;
  waitpid(pid, &status, 0);
  if (!WIFEXITED(status)) throw RunFailed("plot script was killed");
  return WEXITSTATUS(status);
}

}  // namespace

void add_plot(Commands& c) {
  c.add_inputs_to_dir("plot", "charts (PNG and SVG) of results.json files, build/eval --json results or an advise --json file",
                      "FILE",
                      "DIR/results.json, results of build/eval --json, or advise --json output; several are charted together",
                      run_plot_script);
}

}  // namespace bvhlab::cli
