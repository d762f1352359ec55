// `bvhlab summary RESULTS`: the plain-text (or Markdown, or CSV) table of results.
#include <memory>

#include "cli/common.hpp"
#include "measure/summary.hpp"

namespace bvhlab::cli {

void add_summary(Commands& c) {
  Command& cmd = c.add("summary", "the plain-text table of a results.json (or of one build/eval --json result)");
  struct Opts {
    std::string in;
    bool markdown = false, csv = false;
  };
  auto o = std::make_shared<Opts>();
  cmd.app->add_option("RESULTS", o->in, "DIR/results.json, or one result of build/eval --json")->required();
  CLI::Option* md = cmd.app->add_flag("--markdown", o->markdown, "a Markdown table (one Mrays/s column per ray set)");
  cmd.app->add_flag("--csv", o->csv, "CSV, one row per result, nested keys joined with '.' (as DIR/results.csv)")
      ->excludes(md);
  cmd.run = [o] {
    return cmd_summary(o->in, o->csv        ? SummaryFormat::csv
                              : o->markdown ? SummaryFormat::markdown
                                            : SummaryFormat::text);
  };
}

}  // namespace bvhlab::cli
