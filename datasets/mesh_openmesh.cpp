// OpenMesh's readers, for the formats bvhlab does not parse itself (binary PLY,
// binary OFF, and .om through datasets/mesh_om.cpp), into SoupImporter: a
// BaseImporter that records raw vertices and polygons and never builds halfedge
// connectivity, so non-manifold files keep every face in file order.
//
// Each read runs in a forked child under a deadline (run_isolated), so a garbage
// file is one InputError line, never an OpenMesh message, an assert or a hang.
#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/IO/importer/BaseImporter.hh>

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <mutex>

#include "core/child_process.hpp"
#include "core/error.hpp"
#include "datasets/mesh_detail.hpp"

namespace bvhlab::mesh_detail {
namespace {

// OpenMesh writes its diagnostics to omerr/omlog/omout; users should see only our
// line. Its readers also keep per-reader state (the OBJ reader's materials), so
// reads are serialised.
std::mutex& openmesh_mutex() {
  static std::mutex m;
  static std::once_flag once;
  std::call_once(once, [] {
    omerr().disable();
    omlog().disable();
    omout().disable();
  });
  return m;
}

// ---------------------------------------------------------------------------------
// OpenMesh importer that keeps a soup.

// BaseImporter declares the colour and status setters once per handle kind (vertex,
// edge, face), all pure; a soup ignores them, so one layer per kind says so once.
template <class Base, class Handle>
class IgnoreColorAndStatus : public Base {
 public:
  void set_color(Handle, const OpenMesh::Vec3uc&) override {}
  void set_color(Handle, const OpenMesh::Vec4uc&) override {}
  void set_color(Handle, const OpenMesh::Vec3f&) override {}
  void set_color(Handle, const OpenMesh::Vec4f&) override {}
  void set_status(Handle, const OpenMesh::Attributes::StatusInfo&) override {}
};
using SoupImporterBase = IgnoreColorAndStatus<
    IgnoreColorAndStatus<IgnoreColorAndStatus<OpenMesh::IO::BaseImporter, OpenMesh::VertexHandle>, OpenMesh::EdgeHandle>,
    OpenMesh::FaceHandle>;

class SoupImporter final : public SoupImporterBase {
 public:
  using VH = OpenMesh::VertexHandle;
  using FH = OpenMesh::FaceHandle;
  using HH = OpenMesh::HalfedgeHandle;

  VH add_vertex(const OpenMesh::Vec3f& p) override {
    pts_.push_back({p[0], p[1], p[2]});
    return VH(static_cast<int>(pts_.size() - 1));
  }
  VH add_vertex(const OpenMesh::Vec3d& p) override {
    pts_.push_back({static_cast<float>(p[0]), static_cast<float>(p[1]), static_cast<float>(p[2])});
    return VH(static_cast<int>(pts_.size() - 1));
  }
  VH add_vertex() override { return add_vertex(OpenMesh::Vec3f(0.f, 0.f, 0.f)); }
  void set_point(VH vh, const OpenMesh::Vec3f& p) override {
    if (vh.idx() >= 0 && size_t(vh.idx()) < pts_.size()) pts_[vh.idx()] = {p[0], p[1], p[2]};
  }
  // Faces are kept as indices and resolved in triangles(): a PLY file may list its
  // face element before its vertex element.
  FH add_face(const VHandles& v) override {
    if (v.size() < 3) return FH();  // not a polygon; OpenMesh's own kernels refuse it too
    poly_start_.push_back(static_cast<uint32_t>(indices_.size()));
    for (VH h : v) {
      if (h.idx() < 0) bad_index_ = true;
      indices_.push_back(static_cast<uint32_t>(h.idx()));
    }
    return FH(static_cast<int>(poly_start_.size() - 1));
  }
  FH add_face(HH) override { return FH(); }
  HH add_edge(VH, VH) override { return HH(); }

  // Attributes a soup has no use for.
  void add_face_texcoords(FH, VH, const std::vector<OpenMesh::Vec2f>&) override {}
  void add_face_texcoords(FH, VH, const std::vector<OpenMesh::Vec3f>&) override {}
  void set_face_texindex(FH, int) override {}
  void set_halfedge(VH, HH) override {}
  void set_normal(VH, const OpenMesh::Vec3f&) override {}
  void set_normal(VH, const OpenMesh::Vec3d&) override {}
  void set_texcoord(VH, const OpenMesh::Vec2f&) override {}
  void set_next(HH, HH) override {}
  void set_face(HH, FH) override {}
  void request_face_texcoords2D() override {}
  void set_texcoord(HH, const OpenMesh::Vec2f&) override {}
  void set_texcoord(VH, const OpenMesh::Vec3f&) override {}
  void set_texcoord(HH, const OpenMesh::Vec3f&) override {}
  void set_status(HH, const OpenMesh::Attributes::StatusInfo&) override {}
  void set_normal(FH, const OpenMesh::Vec3f&) override {}
  void set_normal(FH, const OpenMesh::Vec3d&) override {}
  void add_texture_information(int, std::string) override {}

  size_t n_vertices() const override { return pts_.size(); }
  size_t n_faces() const override { return poly_start_.size(); }
  size_t n_edges() const override { return 0; }

  // The fanned triangles, or an error message naming what is wrong.
  std::string triangles(std::vector<Triangle>& out) const {
    if (bad_index_) return "a face refers to a vertex that does not exist";
    return fan_polygons(pts_, indices_, poly_start_, out);
  }

 private:
  std::vector<Vec3> pts_;
  std::vector<uint32_t> indices_;
  std::vector<uint32_t> poly_start_;
  bool bad_index_ = false;
};


}  // namespace

// Debian builds OpenMesh with assertions on, and its readers trust what they read:
// fuzzing found a damaged .om aborting in the OM reader, a damaged OBJ face line
// aborting in the OBJ reader (OBJ is now parsed by datasets/mesh_obj.cpp), and ASCII
// PLY garbage looping for ever (ASCII PLY too, datasets/mesh_ply.cpp). Headers are
// checked here, but a reader's whole grammar cannot be without rewriting it, so
// every OpenMesh read runs in a forked child that sends the soup back through a
// pipe, under a deadline: an abort or a hang there is one InputError here.
ReadResult run_isolated(const std::string& path, size_t file_size, const std::function<ReadResult()>& read) {
  std::lock_guard<std::mutex> lock(openmesh_mutex());
  ChildOptions opt;
  // Generous: conference.obj (12 MB) read in about half a second with OpenMesh.
  opt.timeout_s = 10.0 + double(file_size / (1 << 20));
  opt.silence_output = true;  // OpenMesh's assertion messages must not reach the user either
  ChildResult child;
  try {
    child = run_in_child(
        [&](int fd) {
          try {
            ReadResult r = read();
            const uint64_t head[4] = {0, r.faces, r.vertices, r.triangles.size()};
            return write_all(fd, head, sizeof head) &&
                           write_all(fd, r.triangles.data(), r.triangles.size() * sizeof(Triangle))
                       ? 0
                       : 1;
          } catch (const InputError& e) {
            const std::string msg = e.what();
            const uint64_t head[4] = {1, msg.size(), 0, 0};
            return write_all(fd, head, sizeof head) && write_all(fd, msg.data(), msg.size()) ? 0 : 1;
          }
        },
        opt);
  } catch (const InternalError& e) {
    fail(path, e.what());
  }
  const std::string& bytes = child.output;
  const int status = child.status;
  if (child.timed_out) fail(path, "OpenMesh did not finish reading it (malformed file?)");
  if (WIFSIGNALED(status)) fail(path, "is malformed (OpenMesh's reader aborted on it)");
  uint64_t head[4] = {};
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0 || bytes.size() < sizeof head)
    fail(path, "OpenMesh could not read it (malformed file)");
  std::memcpy(head, bytes.data(), sizeof head);
  if (head[0] == 1) throw InputError(bytes.substr(sizeof head, head[1]));
  if (bytes.size() != sizeof head + head[3] * sizeof(Triangle)) fail(path, "OpenMesh could not read it (malformed file)");
  ReadResult r;
  r.faces = head[1];
  r.vertices = head[2];
  r.triangles.resize(head[3]);
  // An empty vector's data() may be null, and memcpy to null is undefined even for 0
  // bytes (UBSan, tests/test_fuzz.cpp).
  if (head[3] > 0)
    std::memcpy(static_cast<void*>(r.triangles.data()), bytes.data() + sizeof head, head[3] * sizeof(Triangle));
  return r;
}

ReadResult read_with_openmesh(const std::string& path, size_t file_size, bool binary) {
  return run_isolated(path, file_size, [&] {
    SoupImporter imp;
    OpenMesh::IO::Options opt;
    if (binary) opt += OpenMesh::IO::Options::Binary;
    if (!OpenMesh::IO::IOManager().read(path, imp, opt))
      fail(path, "OpenMesh could not read it (malformed or unsupported file)");
    ReadResult r;
    if (std::string err = imp.triangles(r.triangles); !err.empty()) fail(path, err);
    r.faces = imp.n_faces();
    r.vertices = imp.n_vertices();
    return r;
  });
}

}  // namespace bvhlab::mesh_detail
