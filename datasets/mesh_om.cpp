// .om, OpenMesh's own binary format. It stores halfedge topology and OpenMesh's OM
// reader insists on a real kernel, so the file is read into a PolyMesh (in an
// isolated child, as every OpenMesh read) and its faces are fanned in face order.
#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/PolyMesh_ArrayKernelT.hh>

#include <cstring>

#include "datasets/mesh_detail.hpp"

namespace bvhlab::mesh_detail {

Scene read_om(const std::string& path, const std::string& data) {
  // Header: 'O' 'M', mesh type, version, then u32 vertex, face and edge counts.
  if (data.size() < 16 || data[0] != 'O' || data[1] != 'M' ||
      (data[2] != 'T' && data[2] != 'Q' && data[2] != 'P'))
    fail(path, "is not an OpenMesh .om file (bad magic)");
  for (int k = 0; k < 3; ++k) {
    uint32_t n;
    std::memcpy(&n, data.data() + 4 + 4 * k, 4);
    if (n > data.size()) fail(path, "wrong counts: .om header declares more elements than the file can hold");
  }
  ReadResult r = run_isolated(path, data.size(), [&] {
    OpenMesh::PolyMesh_ArrayKernelT<> mesh;
    OpenMesh::IO::Options opt;
    if (!OpenMesh::IO::read_mesh(mesh, path, opt)) fail(path, "OpenMesh could not read it (malformed .om file)");
    std::vector<Vec3> pts;
    pts.reserve(mesh.n_vertices());
    for (auto vh : mesh.vertices()) {
      auto p = mesh.point(vh);
      pts.push_back({p[0], p[1], p[2]});
    }
    ReadResult res;
    std::vector<uint32_t> idx;
    // Each face's halfedge loop is walked by hand, not with OpenMesh's circulator: the
    // reader stores a damaged file's next-halfedge links as they are (its checks are
    // assertions, compiled out under NDEBUG), and a loop that never closes, or runs
    // off the halfedge array, would spin until the deadline. A face has at most as
    // many corners as the mesh has halfedges.
    const size_t n_he = mesh.n_halfedges(), n_v = mesh.n_vertices();
    auto valid_he = [&](OpenMesh::HalfedgeHandle h) { return h.is_valid() && size_t(h.idx()) < n_he; };
    for (auto fh : mesh.faces()) {
      idx.clear();
      const OpenMesh::HalfedgeHandle h0 = mesh.halfedge_handle(fh);
      if (!valid_he(h0)) fail(path, "is malformed (a face of the .om file has no valid halfedge)");
      OpenMesh::HalfedgeHandle h = h0;
      do {
        const OpenMesh::VertexHandle vh = mesh.to_vertex_handle(h);
        if (!vh.is_valid() || size_t(vh.idx()) >= n_v || idx.size() >= n_he)
          fail(path, "is malformed (a face's halfedge loop in the .om file does not close)");
        idx.push_back(static_cast<uint32_t>(vh.idx()));
        h = mesh.next_halfedge_handle(h);
        if (!valid_he(h)) fail(path, "is malformed (a face's halfedge loop in the .om file does not close)");
      } while (h != h0);
      if (idx.size() >= 3) fan(pts, idx.data(), idx.size(), res.triangles);
    }
    return res;
  });
  Scene s;
  s.triangles = std::move(r.triangles);
  return s;
}

}  // namespace bvhlab::mesh_detail
