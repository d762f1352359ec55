#include "cli/common.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <memory>
#include <utility>

#include "core/error.hpp"
#include "core/executor.hpp"
#include "measure/eval_options.hpp"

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
  app->add_option("--threads", threads, threads_help(what))->check(range_check(kThreadsRange));
}

void add_json(CLI::App* app, std::string& path, const std::string& what) {
  app->add_option("--json", path, "write " + what + " here ('-' = stdout)");
}

void add_quiet(CLI::App* app, bool& quiet, const std::string& what) { app->add_flag("--quiet", quiet, what); }

void add_eval_options(CLI::App* app, EvalRequest& r, EvalReader command) {
  for (const EvalOption& o : eval_options()) {
    const EvalForm& f = o.form(command);
    if (f.name.empty()) continue;
    const std::string& help = f.help.empty() ? o.help : f.help;
    if (o.type == EvalType::Flag) {
      // Given, it sets the value the option does not start from (so --no-embree=false,
      // like --epo=false, leaves the default).
      app->add_flag_callback(f.name, [&r, &o, on = !f.inverted] { o.set(r, on); }, help);
      continue;
    }
    CLI::Option* opt = app->add_option_function<std::string>(
        f.name, [&r, &o](const std::string& text) { o.set(r, text); }, help);
    if (!o.range_error) continue;
    opt->type_name(o.type_name)->check(o.check);  // Count, Number: as a bound UINT or FLOAT
  }
}

}  // namespace bvhlab::cli
