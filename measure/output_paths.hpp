// Output paths checked before any work, so that a bad path costs nothing: the CLI's
// options and the Python module's arguments alike (`option` is what the caller's user
// typed, for the message).
#pragma once

#include <string>

namespace bvhlab {

// `path` (for option `option`) can be written: not a directory, in an existing directory
// where a file can be created. "-" (stdout) is accepted where `allow_stdout`. Empty:
// nothing to check.
void check_output_file(const std::string& path, const std::string& option, bool allow_stdout = true);
// `dir` (for `option`) is a directory, or can be created with its missing parents: no
// file of that name or above it, and its nearest existing ancestor can be written in.
void check_output_dir(const std::string& dir, const std::string& option);

}  // namespace bvhlab
