// The kinds of failure, kept apart so that each reaches the user as what it is (the
// CLI's exit codes: docs/cli.md, "Exit codes and errors"):
//  - InputError: the user gave a bad file, key or value. The CLI prints its one-line
//    message and exits 2. The message names the input at fault.
//  - OutOfMemory: the input was fine, the machine too small (exit 1; below).
//  - BVHLAB_CHECK: an invariant of our own code broke. Always on; throws InternalError
//    with both values, which the CLI reports with exit 1. Never abort() in library code.
//  - BVHLAB_DCHECK: expensive checks, debug builds only.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace bvhlab {

struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Memory ran out: the message names what was being done and, where known, how much was
// asked for. A std::bad_alloc says neither; where bvhlab allocates big arrays and where a
// stage runs, it becomes this (exit 1: the input was fine, the machine too small).
struct OutOfMemory : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct InternalError : std::logic_error {
  using std::logic_error::logic_error;
};

// A finished run failed one of its own checks (an invalid tree, a nondeterministic
// build, traversal that disagrees with the reference): the input was fine, the result
// is not. The CLI exits 1; Python raises RuntimeError.
struct RunFailed : std::runtime_error {
  using std::runtime_error::runtime_error;
};

namespace detail {
template <class A, class B>
[[noreturn]] void check_failed(const char* expr, const A& a, const B& b, const char* file, int line) {
  std::ostringstream os;
  os << file << ":" << line << ": check failed: " << expr << " (" << a << " vs " << b << ")";
  throw InternalError(os.str());
}
[[noreturn]] inline void check_failed(const char* expr, const char* file, int line) {
  std::ostringstream os;
  os << file << ":" << line << ": check failed: " << expr;
  throw InternalError(os.str());
}
}  // namespace detail

}  // namespace bvhlab

#define BVHLAB_CHECK(cond) \
  do { if (!(cond)) ::bvhlab::detail::check_failed(#cond, __FILE__, __LINE__); } while (0)
#define BVHLAB_CHECK_OP(a, op, b)                                                            \
  do {                                                                                       \
    const auto& bvhlab_a_ = (a);                                                             \
    const auto& bvhlab_b_ = (b);                                                             \
    if (!(bvhlab_a_ op bvhlab_b_))                                                           \
      ::bvhlab::detail::check_failed(#a " " #op " " #b, bvhlab_a_, bvhlab_b_, __FILE__, __LINE__); \
  } while (0)
#define BVHLAB_CHECK_EQ(a, b) BVHLAB_CHECK_OP(a, ==, b)
#define BVHLAB_CHECK_LT(a, b) BVHLAB_CHECK_OP(a, <, b)
#define BVHLAB_CHECK_LE(a, b) BVHLAB_CHECK_OP(a, <=, b)

#ifndef NDEBUG
#define BVHLAB_DCHECK(cond) BVHLAB_CHECK(cond)
#else
#define BVHLAB_DCHECK(cond) do { (void)sizeof(cond); } while (0)
#endif
