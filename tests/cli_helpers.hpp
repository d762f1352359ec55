// Runs the bvhlab binary as a user would (no shell), capturing exit code and output.
#pragma once

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

extern char** environ;

namespace bvhlab::test {

struct CmdResult {
  int code = -1;
  std::string out, err;
};

inline std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A fresh directory per test case under the ctest working directory.
inline std::string scratch_dir(const std::string& name) {
  const auto p = std::filesystem::current_path() / ("scratch_" + name);
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p.string();
}

// A child started by start_cmd, running until finish_cmd waits for it; several may run
// at once (the shards of one sweep, say).
struct RunningCmd {
  pid_t pid = -1;
  std::string out_path, err_path;
};

inline RunningCmd start_cmd(std::vector<std::string> args, const std::string& program = BVHLAB_BINARY) {
  static std::atomic<int> serial{0};
  const std::string tag = std::to_string(::getpid()) + "_" + std::to_string(++serial);
  RunningCmd c{-1, "/tmp/bvhlab_test_out_" + tag, "/tmp/bvhlab_test_err_" + tag};
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 1, c.out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&fa, 2, c.err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  args.insert(args.begin(), program);
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  if (posix_spawn(&c.pid, program.c_str(), &fa, nullptr, argv.data(), environ) != 0) c.pid = -1;
  posix_spawn_file_actions_destroy(&fa);
  return c;
}

inline CmdResult finish_cmd(const RunningCmd& c) {
  CmdResult r;
  if (c.pid > 0) {
    int status = 0;
    waitpid(c.pid, &status, 0);
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }
  r.out = slurp(c.out_path);
  r.err = slurp(c.err_path);
  std::remove(c.out_path.c_str());
  std::remove(c.err_path.c_str());
  return r;
}

inline CmdResult run_cmd(std::vector<std::string> args, const std::string& program = BVHLAB_BINARY) {
  return finish_cmd(start_cmd(std::move(args), program));
}

}  // namespace bvhlab::test
