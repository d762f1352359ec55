#include "measure/output_paths.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

#include "core/error.hpp"

namespace bvhlab {
namespace fs = std::filesystem;

namespace {

// Where access() says yes but writes fail (/proc, read-only mounts): create and remove
// a scratch file in `dir`, as an atomic write there will.
void probe_writable(const fs::path& dir, const std::string& option, const std::string& path) {
  std::string probe = (dir / ".bvhlab-write-check-XXXXXX").string();
  const int fd = ::mkstemp(probe.data());
  if (fd < 0) throw InputError(option + " " + path + ": cannot write in " + dir.string() + " (" + std::strerror(errno) + ")");
  ::close(fd);
  ::unlink(probe.c_str());
}

}  // namespace

void check_output_file(const std::string& path, const std::string& option, bool allow_stdout) {
  if (path.empty() || (allow_stdout && path == "-")) return;
  std::error_code ec;
  if (fs::is_directory(path, ec))
    throw InputError(option + " " + path + ": is a directory; " + option + " names a file");
  fs::path dir = fs::path(path).parent_path();
  if (dir.empty()) dir = ".";
  if (!fs::is_directory(dir, ec)) throw InputError(option + " " + path + ": no directory " + dir.string());
  probe_writable(dir, option, path);
}

void check_output_dir(const std::string& dir, const std::string& option) {
  std::error_code ec;
  if (dir.empty()) return;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
    throw InputError(option + " " + dir + ": exists and is not a directory; " + option + " names a directory");
  // A directory option is created with its missing parents (as `run --out` always
  // was), so what must hold now is that the nearest existing ancestor is a directory
  // this process can write in; nothing is created until the work is done.
  fs::path at = fs::absolute(fs::path(dir), ec);
  while (!fs::exists(at, ec) && at.has_parent_path() && at.parent_path() != at) at = at.parent_path();
  if (!fs::is_directory(at, ec))
    throw InputError(option + " " + dir + ": cannot be created, " + at.string() + " is not a directory");
  probe_writable(at, option, dir);
}

}  // namespace bvhlab
