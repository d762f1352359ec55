// The checks of a mesh file's path that need no reading: its extension names a format
// bvhlab reads, and it is a readable regular file (not a directory).
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "core/error.hpp"
#include "datasets/detail.hpp"

namespace bvhlab::detail {

void check_mesh_path(const std::string& path) {
  const std::string ext = lower_extension(path);
  if (ext != ".off" && ext != ".obj" && ext != ".ply" && ext != ".stl" && ext != ".om")
    throw InputError(path + ": unknown scene extension '" + ext +
                     "' (valid: .off .obj .ply .stl .om, cgal:NAME, proc:NAME)");
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) throw InputError(path + ": cannot open: " + std::strerror(errno));
  if (S_ISDIR(st.st_mode)) throw InputError(path + ": is a directory, not a mesh file");
  if (!S_ISREG(st.st_mode)) throw InputError(path + ": is not a regular file");
  if (::access(path.c_str(), R_OK) != 0) throw InputError(path + ": cannot read: " + std::strerror(errno));
}

}  // namespace bvhlab::detail
