// One executor abstraction (DESIGN.md): the harness decides the thread count, builders
// only use oneTBB algorithms inside it. Determinism rule for everything run here: the
// result may not depend on how TBB splits work, so reductions over floats use
// parallel_deterministic_reduce or fixed chunking, sorts are stable, and task
// results are written to positions fixed before the tasks start.
#pragma once

#include <tbb/global_control.h>
#include <tbb/info.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <memory>
#include <thread>

namespace bvhlab {

// The largest thread count the command line and experiment files accept (0 = all cores).
inline constexpr unsigned kMaxThreads = 1024;

class Executor {
 public:
  // threads == 0: all cores. oneTBB runs at most as many threads as the process has
  // cores, whatever an arena's size, so threads() is what runs: min(asked, cores), and
  // the arena has that size. `keep_arena_size` gives the arena the size asked for
  // (up to kMaxThreads; one of 100000 crashed oneTBB), which changes how work is split
  // but never a result: the determinism tests ask for 8 on 2 cores that way.
  explicit Executor(unsigned threads = 0, bool keep_arena_size = false)
      : requested_(threads == 0 ? default_threads() : std::min(threads, kMaxThreads)),
        threads_(std::min(requested_, default_threads())),
        arena_(static_cast<int>(keep_arena_size ? requested_ : threads_)) {}

  unsigned threads() const { return threads_; }    // threads that run
  unsigned requested() const { return requested_; }  // the arena's size (0 asked: the cores)

  template <class F>
  auto run(F&& f) -> decltype(f()) {
    return arena_.execute(std::forward<F>(f));
  }

  // The cores this process may use (its affinity mask), at least 1.
  static unsigned default_threads() {
    const int n = tbb::info::default_concurrency();
    return n < 1 ? 1 : static_cast<unsigned>(n);
  }

 private:
  unsigned requested_;
  unsigned threads_;
  tbb::task_arena arena_;
};

}  // namespace bvhlab
