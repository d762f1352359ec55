// Work in a forked child under a deadline: see child_process.hpp.
#include "core/child_process.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>
#include <iostream>

#include "core/error.hpp"

namespace bvhlab {

bool write_all(int fd, const void* data, size_t n) {
  const char* p = static_cast<const char*>(data);
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return false;
    p += w;
    n -= size_t(w);
  }
  return true;
}

ChildResult run_in_child(const std::function<int(int fd)>& body, const ChildOptions& o) {
  int fds[2];
  if (::pipe(fds) != 0) throw InternalError(std::string("cannot create a pipe: ") + std::strerror(errno));
  std::cout.flush();  // what is buffered would otherwise be written twice
  std::cerr.flush();
  const auto t0 = std::chrono::steady_clock::now();
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(fds[0]);
    ::close(fds[1]);
    throw InternalError(std::string("cannot fork: ") + std::strerror(errno));
  }
  if (pid == 0) {
    ::close(fds[0]);
    if (o.own_process_group) ::setpgid(0, 0);
    if (o.silence_output) {
      const int devnull = ::open("/dev/null", O_WRONLY);
      if (devnull >= 0) {
        ::dup2(devnull, STDOUT_FILENO);
        ::dup2(devnull, STDERR_FILENO);
      }
    }
    for (int sig : {SIGABRT, SIGSEGV, SIGBUS, SIGFPE, SIGILL}) ::signal(sig, SIG_DFL);
    int status = 1;
    try {
      status = body(fds[1]);
    } catch (...) {
    }
    ::close(fds[1]);
    ::_exit(status);  // never the parent's exit handlers or static destructors (TBB, Embree)
  }
  ::close(fds[1]);
  ChildResult r;
  char buf[1 << 16];
  for (;;) {
    const double left = o.timeout_s - std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (left <= 0) {
      r.timed_out = true;
      break;
    }
    pollfd pfd{fds[0], POLLIN, 0};
    const int pr = ::poll(&pfd, 1, int(std::min(left, 1.0) * 1000) + 1);
    if (pr <= 0) continue;  // a timeout of the poll, or EINTR: look at the deadline again
    const ssize_t n = ::read(fds[0], buf, sizeof buf);
    if (n > 0) {
      r.output.append(buf, size_t(n));
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    break;  // the child closed its end: done, or dead
  }
  ::close(fds[0]);
  if (r.timed_out) ::kill(pid, SIGKILL);
  while (::waitpid(pid, &r.status, 0) < 0 && errno == EINTR) {
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace bvhlab
