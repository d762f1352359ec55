// What every `bvhlab` subcommand shares: the options declared once (--threads, --json,
// --quiet), the checks of output and input paths made before any work, and the table
// of subcommands that cli_main parses and dispatches. Each subcommand lives in its own
// file here and adds itself with add_<name>(Commands&).
#pragma once

#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <vector>

namespace bvhlab::cli {

// One subcommand: its CLI11 app and what runs when it was given (returns the exit code).
struct Command {
  CLI::App* app = nullptr;
  std::function<int()> run;
};

class Commands {
 public:
  explicit Commands(CLI::App& root) : root_(root) {}
  // Adds subcommand `name`; set the returned Command's run after declaring options.
  Command& add(const std::string& name, const std::string& help);
  CLI::App& root() { return root_; }
  const std::vector<Command>& all() const { return commands_; }

 private:
  CLI::App& root_;
  std::vector<Command> commands_;
};

// The shared options.
void add_threads(CLI::App* app, unsigned& threads, const std::string& what = "threads");
void add_json(CLI::App* app, std::string& path, const std::string& what = "the result JSON");
void add_quiet(CLI::App* app, bool& quiet, const std::string& what = "no table on stdout");

// Checked before any work, so a bad path costs nothing: `path` (for option `option`)
// can be written: not a directory, in an existing directory where a file can be
// created. "-" (stdout) is accepted where `allow_stdout`. Empty: nothing to check.
void check_output_file(const std::string& path, const std::string& option, bool allow_stdout = true);
// `dir` (for `option`) is a directory or can be created: no file of that name.
void check_output_dir(const std::string& dir, const std::string& option);

// The subcommands, one file each.
void add_builders(Commands&);
void add_scenes(Commands&);
void add_info(Commands&);
void add_check(Commands&);
void add_build(Commands&);
void add_eval(Commands&);
void add_export(Commands&);
void add_run(Commands&);
void add_merge(Commands&);
void add_plot(Commands&);
void add_summary(Commands&);
void add_stress(Commands&);
void add_advise(Commands&);

}  // namespace bvhlab::cli
