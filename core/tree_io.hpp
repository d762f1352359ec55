// Tree file version 1 (docs/tree-format.md, docs/tree-format.md). Writes are atomic
// (temporary file + rename) so a failed run never leaves a half-written tree.
#pragma once

#include <cstdint>
#include <string>

#include "core/tree.hpp"

namespace bvhlab {

inline constexpr char kTreeMagic[8] = {'B', 'V', 'H', 'L', 'T', 'R', 'E', 'E'};
inline constexpr uint32_t kTreeVersion = 1;
inline constexpr size_t kTreeHeaderBytes = 40;

struct TreeFile {
  Tree tree;
  uint32_t triangle_count = 0;
  uint64_t scene_hash = 0;
};

void write_tree(const std::string& path, const Tree& tree, uint32_t triangle_count, uint64_t scene_hash);
// Throws InputError naming the file on bad magic, version, size, truncation, reserved
// bits, or node/ref indices out of range.
TreeFile read_tree(const std::string& path);

// The same encoding in memory, for tests and for comparing trees byte for byte.
std::string encode_tree(const Tree& tree, uint32_t triangle_count, uint64_t scene_hash);
TreeFile decode_tree(const std::string& bytes, const std::string& name);

// Throws InputError when a tree file does not belong to `scene` (hash or count).
void expect_tree_matches(const TreeFile& file, const Scene& scene, const std::string& path);

// Writes `data` to `path` atomically; shared by every writer of output files.
void write_file_atomic(const std::string& path, const std::string& data);

// Removes what write_file_atomic left behind in `dir` when its process was killed
// between writing and renaming: files named *.tmp.HOST.PID of this host whose PID is no
// longer running. Another host's files are left alone (their processes cannot be
// asked). Best effort: a file that cannot be removed is left.
void remove_stale_temporaries(const std::string& dir);

}  // namespace bvhlab
