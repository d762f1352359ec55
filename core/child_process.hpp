// Running a piece of work in a forked child under a deadline, for work that may crash
// or hang in code bvhlab does not own: OpenMesh's readers (datasets/) and the stress
// cases (tools/stress.cpp). The child writes its answer to a pipe; the parent
// reads until the child closes it or the deadline passes, then kills it if need be.
#pragma once

#include <functional>
#include <string>

namespace bvhlab {

struct ChildOptions {
  double timeout_s = 60.0;
  bool silence_output = false;     // the child's stdout and stderr to /dev/null
  bool own_process_group = false;  // setpgid(0, 0), so a signal to the group spares the parent
};

struct ChildResult {
  std::string output;      // every byte the child wrote to its fd
  bool timed_out = false;  // killed at the deadline
  int status = 0;          // waitpid's status (WIFEXITED, WIFSIGNALED, ...)
  double seconds = 0.0;
};

// `body(fd)` runs in the child; its return value is the child's exit status. A crash
// there ends the child alone: the crash signals get their default actions back, so a
// handler of the parent's (a test framework's) never runs in it, and the child leaves
// by _exit, never by the parent's exit handlers. Throws InternalError if the pipe or
// the fork cannot be made.
ChildResult run_in_child(const std::function<int(int fd)>& body, const ChildOptions& options);

// Writes all of `n` bytes (retrying after EINTR and partial writes); false on an error.
bool write_all(int fd, const void* data, size_t n);

}  // namespace bvhlab
