#include "core/tree_io.hpp"

#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/error.hpp"
#include "core/scene.hpp"

namespace bvhlab {
namespace {

// The host is little-endian x86-64/ARM64 in practice, but write bytes explicitly so
// the format does not depend on it.
// A cursor over a buffer sized in advance: one byte-wise little-endian store per
// field (the compiler makes it one move on a little-endian host), no per-byte
// capacity check as push_back would do for 32 bytes of every node.
struct Writer {
  char* p;
  void u32(uint32_t v) {
    for (int k = 0; k < 4; ++k) *p++ = static_cast<char>((v >> (8 * k)) & 0xff);
  }
  void u64(uint64_t v) {
    for (int k = 0; k < 8; ++k) *p++ = static_cast<char>((v >> (8 * k)) & 0xff);
  }
  void f32(float f) {
    uint32_t u;
    std::memcpy(&u, &f, 4);
    u32(u);
  }
};
uint32_t get_u32(const std::string& s, size_t off) {
  uint32_t v = 0;
  for (int k = 0; k < 4; ++k) v |= uint32_t(static_cast<unsigned char>(s[off + k])) << (8 * k);
  return v;
}
uint64_t get_u64(const std::string& s, size_t off) {
  return uint64_t(get_u32(s, off)) | (uint64_t(get_u32(s, off + 4)) << 32);
}
float get_f32(const std::string& s, size_t off) {
  uint32_t u = get_u32(s, off);
  float f;
  std::memcpy(&f, &u, 4);
  return f;
}

}  // namespace

std::string encode_tree(const Tree& tree, uint32_t triangle_count, uint64_t scene_hash) {
  std::string s(kTreeHeaderBytes + tree.nodes.size() * 32 + tree.refs.size() * 4, '\0');
  std::memcpy(s.data(), kTreeMagic, 8);
  Writer w{s.data() + 8};
  w.u32(kTreeVersion);
  w.u32(tree.spatial_splits ? 1u : 0u);
  w.u32(static_cast<uint32_t>(tree.nodes.size()));
  w.u32(static_cast<uint32_t>(tree.refs.size()));
  w.u32(triangle_count);
  w.u32(0);
  w.u64(scene_hash);
  for (const Node& n : tree.nodes) {
    w.f32(n.bounds.min.x); w.f32(n.bounds.min.y); w.f32(n.bounds.min.z);
    w.f32(n.bounds.max.x); w.f32(n.bounds.max.y); w.f32(n.bounds.max.z);
    w.u32(n.first);
    w.u32(n.count);
  }
  for (uint32_t r : tree.refs) w.u32(r);
  BVHLAB_CHECK(w.p == s.data() + s.size());
  return s;
}

TreeFile decode_tree(const std::string& s, const std::string& name) {
  auto fail = [&](const std::string& what) -> InputError { return InputError(name + ": " + what); };
  if (s.size() < kTreeHeaderBytes) {
    if (s.size() >= 8 && std::memcmp(s.data(), kTreeMagic, 8) != 0) throw fail("not a bvhlab tree file (bad magic)");
    throw fail("truncated tree file: " + std::to_string(s.size()) + " bytes, the header alone is 40");
  }
  if (std::memcmp(s.data(), kTreeMagic, 8) != 0) throw fail("not a bvhlab tree file (bad magic)");
  const uint32_t version = get_u32(s, 8);
  if (version != kTreeVersion)
    throw fail("tree file version " + std::to_string(version) + ", this bvhlab reads version " +
               std::to_string(kTreeVersion));
  const uint32_t flags = get_u32(s, 12);
  if (flags & ~1u) throw fail("unknown flag bits " + std::to_string(flags & ~1u) + " in tree file");
  const uint32_t node_count = get_u32(s, 16), ref_count = get_u32(s, 20);
  TreeFile f;
  f.triangle_count = get_u32(s, 24);
  if (get_u32(s, 28) != 0) throw fail("reserved header field is not 0");
  f.scene_hash = get_u64(s, 32);
  const uint64_t expect = kTreeHeaderBytes + uint64_t(node_count) * 32 + uint64_t(ref_count) * 4;
  if (s.size() < expect)
    throw fail("truncated tree file: " + std::to_string(s.size()) + " bytes, header says " + std::to_string(expect));
  if (s.size() > expect)
    throw fail("tree file has " + std::to_string(s.size() - expect) + " trailing bytes after the reference array");
  f.tree.spatial_splits = flags & 1u;
  f.tree.nodes.resize(node_count);
  size_t off = kTreeHeaderBytes;
  for (uint32_t i = 0; i < node_count; ++i, off += 32) {
    Node& n = f.tree.nodes[i];
    n.bounds.min = {get_f32(s, off), get_f32(s, off + 4), get_f32(s, off + 8)};
    n.bounds.max = {get_f32(s, off + 12), get_f32(s, off + 16), get_f32(s, off + 20)};
    n.first = get_u32(s, off + 24);
    n.count = get_u32(s, off + 28);
    // Index ranges are checked here, not only in check_tree, so that no reader can
    // ever index out of bounds on a hostile file.
    if (n.count == 0) {
      if (uint64_t(n.first) + 1 >= node_count)
        throw fail("node " + std::to_string(i) + " has child index " + std::to_string(n.first) +
                   " out of range (node_count " + std::to_string(node_count) + ")");
    } else if (uint64_t(n.first) + n.count > ref_count) {
      throw fail("leaf " + std::to_string(i) + " references " + std::to_string(n.first) + ".." +
                 std::to_string(uint64_t(n.first) + n.count - 1) + " beyond ref_count " + std::to_string(ref_count));
    }
  }
  f.tree.refs.resize(ref_count);
  for (uint32_t i = 0; i < ref_count; ++i, off += 4) {
    f.tree.refs[i] = get_u32(s, off);
    if (f.tree.refs[i] >= f.triangle_count)
      throw fail("reference " + std::to_string(i) + " names triangle " + std::to_string(f.tree.refs[i]) +
                 " but the scene has " + std::to_string(f.triangle_count));
  }
  if (node_count == 0 && ref_count != 0) throw fail("tree has references but no nodes");
  return f;
}

namespace {
std::string host_name() {
  char host[256] = {};
  if (::gethostname(host, sizeof host - 1) != 0) host[0] = 0;
  return host;
}
}  // namespace

void write_file_atomic(const std::string& path, const std::string& data) {
  // Unique per process and machine: shards on several nodes may write into one shared
  // directory, and two nodes can run processes with the same pid.
  const std::string tmp = path + ".tmp." + host_name() + "." + std::to_string(::getpid());
  {
    // The system's reason (errno) goes into each message: "Read-only file system" tells
    // a user more than "cannot open".
    errno = 0;
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError(path + ": cannot open for writing (" + std::strerror(errno ? errno : EIO) + ")");
    out.write(data.data(), static_cast<std::streamsize>(data.size()));
    out.flush();
    if (!out) {
      const int err = errno ? errno : EIO;
      out.close();
      std::remove(tmp.c_str());
      throw InputError(path + ": write failed (" + std::strerror(err) + ")");
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    std::remove(tmp.c_str());
    throw InputError(path + ": cannot replace the file (" + std::strerror(err) + ")");
  }
}

void remove_stale_temporaries(const std::string& dir) {
  const std::string mark = ".tmp." + host_name() + ".";
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    const size_t at = name.rfind(mark);
    if (at == std::string::npos || at == 0) continue;
    const std::string digits = name.substr(at + mark.size());
    if (digits.empty() || digits.size() > 9 || digits.find_first_not_of("0123456789") != std::string::npos) continue;
    const pid_t pid = static_cast<pid_t>(std::stol(digits));
    // kill(pid, 0) tests for a process without signalling it; EPERM means it exists.
    if (pid == ::getpid() || ::kill(pid, 0) == 0 || errno != ESRCH) continue;
    std::filesystem::remove(entry.path(), ec);
  }
}

void write_tree(const std::string& path, const Tree& tree, uint32_t triangle_count, uint64_t scene_hash) {
  write_file_atomic(path, encode_tree(tree, triangle_count, scene_hash));
}

TreeFile read_tree(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw InputError(path + ": is a directory, not a tree file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open tree file");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw InputError(path + ": read error");
  return decode_tree(ss.str(), path);
}

void expect_tree_matches(const TreeFile& file, const Scene& scene, const std::string& path) {
  if (file.triangle_count != scene.triangle_count())
    throw InputError(path + ": tree was built for " + std::to_string(file.triangle_count) +
                     " triangles, scene " + scene.name + " has " + std::to_string(scene.triangle_count()));
  const uint64_t h = scene_hash(scene);
  if (file.scene_hash != h)
    throw InputError(path + ": scene hash mismatch: tree " + hash_hex(file.scene_hash) + ", scene " + scene.name +
                     " " + hash_hex(h));
}

}  // namespace bvhlab
