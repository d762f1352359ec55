// `bvhlab stress` (issue 6): every registered builder and pass on every scene of the
// robustness corpus, each case in a child process with a time limit, so a crash or a
// hang of any method (Embree's included) is an outcome in the matrix, not the end of
// the run. Outcomes: ok, clear-error (the method refused with a message), invalid
// (an invariant of docs/tree-format.md broke), wrong-hits (traversal disagrees with the
// reference), timeout, crash (signal). docs/robustness.md explains each case.
#pragma once

#include <functional>
#include <string>
#include <vector>

namespace bvhlab {

struct StressOptions {
  std::vector<std::string> scenes;     // empty: the whole corpus
  std::vector<std::string> pipelines;  // empty: every builder, and every pass after one builder
  double timeout_s = 60.0;
  std::string json_out;                // matrix as JSON
  std::string markdown_out;            // the table for docs/robustness.md
  unsigned threads = 0;
  bool quiet = false;
};

// The isolation every stress case runs under, for any child body: `body` runs in a
// forked child and writes JSON lines to the fd it is given: {"phase": P} while it
// works, then one {"outcome": O, "message": M, ...}. The outcome is O; or "timeout"
// when no outcome came within timeout_s (the child is killed); or "crash" when the
// child died of a signal or exited without writing an outcome. `json`: the outcome
// line as stress records it (with "seconds").
struct IsolatedOutcome {
  std::string outcome, message, json;
};
IsolatedOutcome run_isolated(const std::function<void(int fd)>& body, double timeout_s);

// Every pipeline stress tries by default: each builder alone, then each pass after
// binned_sah and lbvh (refit moves the tree to the same scene, an identity refit).
std::vector<std::string> stress_pipelines();

// Exit 0 when none of bvhlab's own builders crashed, hung or broke an invariant
// (Embree's outcomes are recorded as they are), 1 otherwise.
int cmd_stress(const StressOptions& o);

}  // namespace bvhlab
