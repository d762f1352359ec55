// Tests of datasets/: every scene form of docs/scenes.md, exact triangle counts on
// real meshes, the corpus of bad files (each one InputError naming the file),
// procedural determinism, the scene hash, and Loop subdivision counts.
#include <catch2/catch.hpp>

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/PolyMesh_ArrayKernelT.hh>

#include <unistd.h>

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <optional>
#include <string>
#include <tuple>
#include <utility>

#include "core/error.hpp"
#include "core/scene.hpp"
#include "datasets/detail.hpp"
#include "datasets/scenes.hpp"

// Each test file's names live in a namespace of their own, so that the files can be
// compiled together (tests/CMakeLists.txt: a unity build).
namespace test_datasets_cases {

namespace fs = std::filesystem;
using namespace bvhlab;

namespace {

const std::string kCorpus = BVHLAB_CORPUS_DIR;
const std::string kShared = BVHLAB_SOURCE_DIR "/../shared/scenes";

// A fresh folder per test case, removed at the end.
struct TempDir {
  fs::path path;
  TempDir() {
    path = fs::temp_directory_path() / ("bvhlab-test-datasets-" + std::to_string(::getpid()) + "-" +
                                        std::to_string(counter()++));
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::string write(const std::string& name, const std::string& data) const {
    std::ofstream(path / name, std::ios::binary) << data;
    return (path / name).string();
  }
  static int& counter() {
    static int c = 0;
    return c;
  }
};

// The face count that an OFF file's own header declares.
uint64_t off_header_faces(const std::string& path) {
  std::ifstream in(path);
  std::string tok;
  in >> tok;  // keyword
  uint64_t v = 0, f = 0;
  in >> v >> f;
  return f;
}

// The error message of loading `arg`, or "" if it loaded.
std::string load_error(const std::string& arg) {
  try {
    load_scene(arg, true);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

// Independent reimplementation of the scene hash of docs/scenes.md: the float bytes as the host stores
// them (checked little-endian), FNV-1a 64 over them.
uint64_t reference_hash(const std::vector<float>& floats) {
  static_assert(std::endian::native == std::endian::little);
  std::vector<unsigned char> bytes(floats.size() * 4);
  std::memcpy(bytes.data(), floats.data(), bytes.size());
  uint64_t h = 14695981039346656037ull;  // FNV-1a 64 offset basis
  for (unsigned char b : bytes) {
    h ^= b;
    h *= 1099511628211ull;  // FNV-1a 64 prime
  }
  return h;
}

bool have_cgal() {
  return fs::exists("/usr/share/doc/libcgal-dev/data.tar.gz") || std::getenv("BVHLAB_CGAL_DATA");
}

}  // namespace

TEST_CASE("default cgal meshes load with the OFF header's face count", "[datasets]") {
  if (!have_cgal()) { WARN("libcgal-demo not installed; skipped"); return; }
  for (const std::string& name : default_scenes()) {
    INFO(name);
    REQUIRE(name.rfind("cgal:", 0) == 0);
    const std::string path = detail::cgal_mesh_path(name.substr(5));
    Scene s = load_scene(name, true);
    CHECK(s.name == name);
    CHECK(s.triangle_count() > 0);
    CHECK(s.triangle_count() == off_header_faces(path));
    CHECK(s.excluded.empty());
  }
}

TEST_CASE("cgal: COFF mesh (dino) and unknown names", "[datasets]") {
  if (!have_cgal()) { WARN("libcgal-demo not installed; skipped"); return; }
  const std::string path = detail::cgal_mesh_path("dino");
  Scene s = load_scene("cgal:dino", true);
  CHECK(s.triangle_count() == off_header_faces(path));
  CHECK(s.triangle_count() == 7828);

  const std::string err = load_error("cgal:no_such_mesh");
  CHECK_THAT(err, Catch::Contains("no_such_mesh") && Catch::Contains("bvhlab scenes"));
  CHECK_THAT(load_error("cgal:../etc/passwd"), Catch::Contains("bvhlab scenes"));
  CHECK_THAT(load_error("cgal:"), Catch::Contains("bvhlab scenes"));
}

TEST_CASE("builtin_scenes lists every cgal mesh and every proc scene", "[datasets]") {
  auto list = builtin_scenes();
  auto has = [&](const std::string& n) {
    for (const auto& d : list)
      if (d.name == n) return !d.summary.empty();
    return false;
  };
  for (const char* p : {"proc:grid", "proc:random", "proc:teapot_in_stadium", "proc:single", "proc:empty",
                        "proc:sphere", "proc:identical", "proc:coincident", "proc:degenerate", "proc:needles",
                        "proc:nan_mixed", "proc:flat", "proc:soup"})
    CHECK(has(p));
  if (have_cgal()) {
    for (const std::string& n : default_scenes()) CHECK(has(n));
    CHECK(has("cgal:dino"));
    size_t cgal = 0;
    for (const auto& d : list) cgal += d.name.rfind("cgal:", 0) == 0;
    CHECK(cgal > 100);  // the mesh set holds about 150 OFF files
  }
}

TEST_CASE("shared scenes have their exact triangle counts", "[datasets][shared]") {
  if (!fs::is_directory(kShared)) { WARN("no " << kShared << "; skipped"); return; }
  // The hashes are those OpenMesh's OBJ reader gave before bvhlab read OBJ itself:
  // the same triangles, in the same order, with the same float values.
  const std::tuple<const char*, uint32_t, uint64_t> expected[] = {{"conference.obj", 331179, 0x48741758283c8287ull},
                                                                  {"sibenik.obj", 75284, 0x16d67f3ac3d08186ull},
                                                                  {"sponza.obj", 66454, 0x698b1729a0bf0e9full},
                                                                  {"classroom.obj", 103832, 0xb25e95f5c995bb2cull}};
  for (const auto& [file, count, hash] : expected) {
    INFO(file);
    Scene s = load_scene(kShared + "/" + file, true);
    CHECK(s.triangle_count() == count);
    CHECK(s.excluded.empty());
    CHECK(hash_hex(scene_hash(s)) == hash_hex(hash));
  }
}

TEST_CASE("bad files throw InputError naming the file", "[datasets][corpus]") {
  const char* bad[] = {"empty.off",        "truncated.off",  "wrong_counts.off", "huge_counts.off",
                       "bad_index.off",    "garbage.off",    "garbage.ply",      "garbage.stl",
                       "garbage.obj",      "garbage_body.ply", "huge_counts.ply", "huge_counts.stl",
                       "openmesh_assert.obj", "does_not_exist.off"};
  for (const char* name : bad) {
    INFO(name);
    const std::string err = load_error(kCorpus + "/" + name);
    CHECK_THAT(err, Catch::Contains(name));
    CHECK(err.find('\n') == std::string::npos);
  }
  CHECK_THAT(load_error(kCorpus + "/truncated.off"), Catch::Contains("truncated"));
  CHECK_THAT(load_error(kCorpus + "/wrong_counts.off"), Catch::Contains("wrong counts"));
  CHECK_THAT(load_error(kCorpus + "/huge_counts.off"), Catch::Contains("wrong counts"));
  CHECK_THAT(load_error(kCorpus + "/empty.off"), Catch::Contains("empty"));
  // OpenMesh's OBJ reader asserted (aborted) on this one; bvhlab's own names the line.
  CHECK_THAT(load_error(kCorpus + "/openmesh_assert.obj"),
             Catch::Contains("malformed") && Catch::Contains("line 6") && Catch::Contains("'/1'"));
  CHECK_THAT(load_error(kCorpus + "/does_not_exist.off"), Catch::Contains("No such file"));
  CHECK_THAT(load_error(kCorpus), Catch::Contains("unknown scene extension"));

  TempDir dir;
  // A directory named like a mesh, and valid OFF content under an unlisted extension.
  fs::create_directory(dir.path / "folder.off");
  CHECK_THAT(load_error((dir.path / "folder.off").string()), Catch::Contains("directory"));
  const std::string off = "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  CHECK_THAT(load_error(dir.write("tri.txt", off)), Catch::Contains("tri.txt") && Catch::Contains(".txt"));
  CHECK_THAT(load_error(dir.write("noext", off)), Catch::Contains("noext"));
  if (::geteuid() != 0) {  // root reads anything
    const std::string p = dir.write("locked.off", off);
    fs::permissions(p, fs::perms::none);
    CHECK_THAT(load_error(p), Catch::Contains("locked.off"));
  }
}

TEST_CASE("non-finite vertices are kept and excluded", "[datasets][corpus]") {
  Scene s = load_scene(kCorpus + "/nan_coords.off", true);
  CHECK(s.triangle_count() == 8);
  CHECK(s.excluded == std::vector<uint32_t>{0, 1, 6, 7});
  CHECK(s.included_count() == 4);
  // The quad (face 2: 1 2 5 4) fans into (1,2,5) and (1,5,4).
  CHECK(s.triangles[2].v0 == Vec3(1, 0, 0));
  CHECK(s.triangles[2].v1 == Vec3(2, 0, 0));
  CHECK(s.triangles[2].v2 == Vec3(2, 1, 0));
  CHECK(s.triangles[3].v2 == Vec3(1, 1, 0));
  CHECK(s.bounds() == Aabb{{0, 0, 0}, {2, 2, 0}});

  // Unless quiet, one warning line with the count.
  std::ostringstream captured;
  std::streambuf* old = std::cerr.rdbuf(captured.rdbuf());
  load_scene(kCorpus + "/nan_coords.off");
  std::cerr.rdbuf(old);
  const std::string warning = captured.str();
  CHECK_THAT(warning, Catch::Contains("4 of 8 triangles") && Catch::Contains("nan_coords.off"));
  CHECK(std::count(warning.begin(), warning.end(), '\n') == 1);
}

TEST_CASE("every file format reads as a soup in file order", "[datasets]") {
  TempDir dir;
  SECTION("OBJ: groups merged, quads fanned, negative indices") {
    const std::string obj =
        "# two groups\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\ng a\nf 1 2 3 4\ng b\nv 0 0 1\nf -1 1 2\n";
    Scene s = load_scene(dir.write("quad.OBJ", obj), true);  // extension case does not matter
    REQUIRE(s.triangle_count() == 3);
    CHECK(s.triangles[0].v2 == Vec3(1, 1, 0));
    CHECK(s.triangles[1].v2 == Vec3(0, 1, 0));
    CHECK(s.triangles[2].v0 == Vec3(0, 0, 1));
    CHECK_THAT(load_error(dir.write("bad.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n")), Catch::Contains("bad.obj"));
    CHECK_THAT(load_error(dir.write("nofaces.obj", "v 0 0 0\n")), Catch::Contains("no faces"));
    // The OBJ rules in detail: the "[obj]" test cases below.
  }
  SECTION("PLY ascii") {
    const std::string ply =
        "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
        "element face 2\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n"
        "4 0 1 2 3\n3 0 0 0\n";
    Scene s = load_scene(dir.write("m.Ply", ply), true);
    REQUIRE(s.triangle_count() == 3);
    CHECK(s.triangles[1].v1 == Vec3(1, 1, 0));
  }
  SECTION("PLY ascii: non-finite coordinates are excluded, broken bodies are errors naming the element") {
    const std::string head =
        "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty double z\n"
        "element face 2\nproperty list uchar int vertex_indices\nproperty uchar red\nend_header\n";
    // OpenMesh's reader stopped at `nan` and loaded no faces; docs/scenes.md excludes the
    // triangle that uses it and keeps the rest.
    Scene s = load_scene(dir.write("nan.ply", head + "0 0 0\n1 0 0\n0 1 0.1\nnan 1 1e400\n3 0 1 2 7\n3 1 2 3 7\n"), true);
    REQUIRE(s.triangle_count() == 2);
    CHECK(s.triangles[0].v2 == Vec3(0, 1, 0.1f));  // double read as double, then rounded to float
    CHECK(s.excluded == std::vector<uint32_t>{1});
    CHECK(std::isinf(s.triangles[1].v2.z));
    // OpenMesh read a truncated last face as a whole one, inventing its last index.
    CHECK_THAT(load_error(dir.write("trunc.ply", head + "0 0 0\n1 0 0\n0 1 0\n1 1 1\n3 0 1 2 7\n3 1 2")),
               Catch::Contains("trunc.ply") && Catch::Contains("truncated") && Catch::Contains("'face' item 1"));
    CHECK_THAT(load_error(dir.write("junk.ply", head + "0 0 0\n1 0 0\n0 1 0\n1 1 x1\n3 0 1 2 7\n3 1 2 3 7\n")),
               Catch::Contains("junk.ply") && Catch::Contains("'x1'") && Catch::Contains("'vertex' item 3"));
    CHECK_THAT(load_error(dir.write("more.ply", head + "0 0 0\n1 0 0\n0 1 0\n1 1 1\n3 0 1 2 7\n3 1 2 3 7\n3 0 1 2 7\n")),
               Catch::Contains("more.ply") && Catch::Contains("wrong counts"));
    CHECK_THAT(load_error(dir.write("idx.ply", head + "0 0 0\n1 0 0\n0 1 0\n1 1 1\n3 0 1 2 7\n3 1 2 4 7\n")),
               Catch::Contains("idx.ply") && Catch::Contains("vertex 4"));
    CHECK_THAT(load_error(dir.write("neg.ply", head + "0 0 0\n1 0 0\n0 1 0\n1 1 1\n3 0 1 2 7\n3 1 -2 3 7\n")),
               Catch::Contains("neg.ply") && Catch::Contains("does not exist"));
    // A format line OpenMesh cannot read made it loop for ever, in ASCII and binary.
    std::string bad = head;
    bad.replace(bad.find("ascii 1.0"), 9, "binary_little_endian nan");
    CHECK_THAT(load_error(dir.write("version.ply", bad + std::string(64, '\0'))),
               Catch::Contains("version.ply") && Catch::Contains("format line"));
    bad = head;
    bad.replace(bad.find("property uchar red"), 18, "property uchr red");
    CHECK_THAT(load_error(dir.write("type.ply", bad + "0 0 0\n")), Catch::Contains("type.ply") && Catch::Contains("property"));
  }
  SECTION("STL ascii and binary keep degenerate and non-finite triangles") {
    const std::string stl =
        "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\n"
        "facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 0 0 0\nvertex 0 0 0\nendloop\nendfacet\nendsolid x\n";
    Scene a = load_scene(dir.write("a.stl", stl), true);
    CHECK(a.triangle_count() == 2);
    std::string bin(80, 's');
    auto put = [&](uint32_t u) { for (int k = 0; k < 4; ++k) bin.push_back(char((u >> (8 * k)) & 0xff)); };
    auto putf = [&](float f) { put(std::bit_cast<uint32_t>(f)); };
    put(2);
    for (float f : {0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f}) putf(f);
    bin += std::string(2, '\0');
    for (float f : {0.f, 0.f, 1.f, NAN, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f}) putf(f);
    bin += std::string(2, '\0');
    bin.resize(84 + 100);
    Scene b = load_scene(dir.write("b.STL", bin), true);
    CHECK(b.triangle_count() == 2);
    CHECK(b.excluded == std::vector<uint32_t>{1});
    CHECK(scene_hash(b) != 0);
  }
  SECTION("OM written by OpenMesh") {
    OpenMesh::PolyMesh_ArrayKernelT<> m;
    auto v0 = m.add_vertex({0, 0, 0}), v1 = m.add_vertex({1, 0, 0}), v2 = m.add_vertex({1, 1, 0}),
         v3 = m.add_vertex({0, 1, 0}), v4 = m.add_vertex({2, 0, 0});
    m.add_face(std::vector<decltype(v0)>{v0, v1, v2, v3});
    m.add_face(v1, v4, v2);
    const std::string p = (dir.path / "m.om").string();
    REQUIRE(OpenMesh::IO::write_mesh(m, p));
    Scene s = load_scene(p, true);
    CHECK(s.triangle_count() == 3);
    CHECK(s.bounds() == Aabb{{0, 0, 0}, {2, 1, 0}});
  }
  SECTION("OM whose face loop never closes: refused at once, not at the read's deadline") {
    // A damaged file's next-halfedge links are stored as they are; fuzzing found such
    // files spinning OpenMesh's face circulator until the 10 s deadline.
    OpenMesh::PolyMesh_ArrayKernelT<> m;
    auto v0 = m.add_vertex({0, 0, 0}), v1 = m.add_vertex({1, 0, 0}), v2 = m.add_vertex({0, 1, 0});
    const auto f = m.add_face(v0, v1, v2);
    const auto h0 = m.halfedge_handle(f), h1 = m.next_halfedge_handle(h0), h2 = m.next_halfedge_handle(h1);
    m.set_next_halfedge_handle(h2, h1);  // h1 -> h2 -> h1 ...: never back to h0
    const std::string p = (dir.path / "open_loop.om").string();
    REQUIRE(OpenMesh::IO::write_mesh(m, p));
    const auto t0 = std::chrono::steady_clock::now();
    try {
      (void)load_scene(p, true);
      FAIL("a face loop that does not close was loaded");
    } catch (const InputError& e) {
      CHECK_THAT(e.what(), Catch::Contains("open_loop.om") && Catch::Contains("does not close"));
    }
    CHECK(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < 5.0);
  }
  SECTION("binary PLY whose header ends in no whole 'end_header' line: refused at once") {
    // Fuzzing found OpenMesh's PLY reader spinning until the deadline on this header.
    std::string ply = "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
                      "property float y\nproperty float z\nelement face 1\n"
                      "property list uchar int vertex_indices\nend_header_header\n";
    ply += std::string(3 * 12 + 13, '\x01');
    const auto t0 = std::chrono::steady_clock::now();
    try {
      (void)load_scene(dir.write("no_end.ply", ply), true);
      FAIL("a PLY header without an end_header line was loaded");
    } catch (const InputError& e) {
      CHECK_THAT(e.what(), Catch::Contains("no_end.ply") && Catch::Contains("end_header"));
    }
    CHECK(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < 5.0);
  }
  SECTION("COFF with colours, 4OFF, counts on the keyword line") {
    Scene c = load_scene(dir.write("c.off", "COFF\n3 1 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n0 1 0 0 0 0 255\n"
                                            "3 0 1 2 10 20 30\n"), true);
    CHECK(c.triangle_count() == 1);
    Scene h = load_scene(dir.write("h.off", "4OFF 3 1 0\n0 0 0 1\n2 0 0 2\n0 4 0 2\n3 0 1 2\n"), true);
    CHECK(h.triangles[0].v2 == Vec3(0, 2, 0));
  }
}

TEST_CASE("OBJ: every polygon fans in file order with repeated corners and degenerate triangles kept",
          "[datasets][obj]") {
  TempDir dir;
  // 65 vertices, then one face over all of them that closes on vertex 1 again: 66
  // corners, 64 fan triangles (OpenMesh's reader dropped the repeated corner: 63).
  const int n = 65;
  auto p = [](int obj_number) {
    const float i = float(obj_number - 1);
    return Vec3(i, i * i, 0);
  };
  std::string obj, off = "OFF\n" + std::to_string(n) + " 3 0\n";
  for (int i = 1; i <= n; ++i) {
    const Vec3 v = p(i);
    const std::string xyz = std::to_string(int(v.x)) + " " + std::to_string(int(v.y)) + " 0\n";
    obj += "v " + xyz;
    off += xyz;
  }
  obj += "o ring\nf";
  off += "66";
  for (int i = 1; i <= n; ++i) obj += " " + std::to_string(i), off += " " + std::to_string(i - 1);
  obj += " 1\n";
  off += " 0\n";
  // A triangle that repeats a vertex is one degenerate triangle; a pentagon that
  // repeats one in the middle still gives its three. In another group: all merged.
  obj += "g second\nf 1 1 2\nf 1 2 3 2 4\n";
  off += "3 0 0 1\n5 0 1 2 1 3\n";
  const Scene s = load_scene(dir.write("ring.obj", obj), true);
  REQUIRE(s.triangle_count() == 64 + 1 + 3);
  CHECK(s.excluded.empty());
  for (int k = 0; k < 64; ++k) {
    INFO("fan triangle " << k);
    CHECK(s.triangles[k].v0 == p(1));
    CHECK(s.triangles[k].v1 == p(k + 2));
    CHECK(s.triangles[k].v2 == p(k == 63 ? 1 : k + 3));
  }
  CHECK(s.triangles[64].v0 == p(1));
  CHECK(s.triangles[64].v1 == p(1));
  CHECK(s.triangles[64].v2 == p(2));
  const int pentagon[3][3] = {{1, 2, 3}, {1, 3, 2}, {1, 2, 4}};
  for (int k = 0; k < 3; ++k) {
    CHECK(s.triangles[65 + k].v0 == p(pentagon[k][0]));
    CHECK(s.triangles[65 + k].v1 == p(pentagon[k][1]));
    CHECK(s.triangles[65 + k].v2 == p(pentagon[k][2]));
  }
  // The same polygons written as OFF give the same soup, bit for bit.
  const Scene o = load_scene(dir.write("ring.off", off), true);
  CHECK(o.triangle_count() == s.triangle_count());
  CHECK(scene_hash(o) == scene_hash(s));
}

TEST_CASE("OBJ: non-finite and out-of-range coordinates are kept and their triangles excluded",
          "[datasets][obj]") {
  TempDir dir;
  const std::string obj =
      "v 0 0 0\n"
      "v nan 1 0\n"     // 2
      "v 0 1 0\n"       // 3
      "v 1e40 0 0\n"    // 4: beyond float: +inf
      "v -1e40 0 0\n"   // 5: -inf
      "v 1 INF 0\n"     // 6
      "v 1e-50 1 0\n"   // 7: below float: 0
      "v 1 1 1 1\n"     // 8: w is ignored
      "f 1 3 7\n"       // triangle 0
      "f 1 2 3\n"       // 1: nan
      "f 1 3 4 5\n"     // 2, 3: +inf, then -inf
      "f 7 8 3\n"       // 4
      "f 6 7 8\n";      // 5: inf
  const std::string path = dir.write("nonfinite.obj", obj);
  const Scene s = load_scene(path, true);
  REQUIRE(s.triangle_count() == 6);  // OpenMesh's reader skipped the nan line and failed
  CHECK(s.excluded == std::vector<uint32_t>{1, 2, 3, 5});
  CHECK(std::isnan(s.triangles[1].v1.x));
  CHECK(s.triangles[2].v2.x == INFINITY);
  CHECK(s.triangles[3].v2.x == -INFINITY);
  CHECK(s.triangles[5].v0.y == INFINITY);
  CHECK(s.triangles[0].v2 == Vec3(0, 1, 0));
  CHECK(!std::signbit(s.triangles[0].v2.x));
  CHECK(s.triangles[4].v1 == Vec3(1, 1, 1));
  CHECK(s.bounds() == Aabb{{0, 0, 0}, {1, 1, 1}});

  std::ostringstream captured;
  std::streambuf* old = std::cerr.rdbuf(captured.rdbuf());
  load_scene(path);
  std::cerr.rdbuf(old);
  const std::string warning = captured.str();
  CHECK_THAT(warning, Catch::Contains("4 of 6 triangles") && Catch::Contains("nonfinite.obj"));
  CHECK(std::count(warning.begin(), warning.end(), '\n') == 1);
}

TEST_CASE("OBJ: corners v v/t v//n v/t/n with relative and forward indices; bad faces name file and line",
          "[datasets][obj]") {
  TempDir dir;
  const std::string ok =
      "v 0 0 0\nv 1 0 0\nvt 0 0\nvn 0 0 1\nv 0 1 0\n"
      "f 1 2 3\nf 1/1 2/1 3/1\nf 1//1 2//1 3//1\nf 1/1/1 2/1/1 3/1/1\n"
      "f -3 -2 -1\nf -3/1 -2//1 -1/1/1\n"
      "f 1 2 4\n"  // vertex 4 is defined on the next line
      "v 1 1 0\n";
  const Scene s = load_scene(dir.write("corners.obj", ok), true);
  REQUIRE(s.triangle_count() == 7);
  for (uint32_t k = 0; k < 6; ++k) {
    INFO("triangle " << k);
    CHECK(s.triangles[k].v0 == Vec3(0, 0, 0));
    CHECK(s.triangles[k].v1 == Vec3(1, 0, 0));
    CHECK(s.triangles[k].v2 == Vec3(0, 1, 0));
  }
  CHECK(s.triangles[6].v2 == Vec3(1, 1, 0));

  // The message the user report asked for, exactly: OBJ's 1-based numbers and line.
  const std::string five = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nv 0 0 1\n";
  const std::string x = dir.write("x.obj", five + "# filler\n\ng a\ns 1\nvt 0 0\nvn 0 0 1\nf 1 2 7\n");
  CHECK(load_error(x) == x + ": line 12: face refers to vertex 7 but only 5 are defined");

  // Each bad face on line 6, after the five vertices.
  const std::pair<const char*, const char*> bad[] = {
      {"f 1 2", "a polygon needs at least 3"},
      {"f", "a polygon needs at least 3"},
      {"f 1 2 3 extra", "'extra' is malformed"},  // OpenMesh read these two as triangles
      {"f 1 2 3.5", "'3.5' is malformed"},
      {"f 0 1 2", "vertex 0, but OBJ numbers vertices from 1"},
      {"f 1 -0 2", "vertex -0, but OBJ numbers vertices from 1"},
      {"f 1 2 6", "vertex 6 but only 5 are defined"},
      {"f 1 2 -6", "vertex -6 but only 5 are defined before it"},
      {"f 1 2 99999999999999999999999", "but only 5 are defined"},
      {"f /1 /1 /1", "'/1' is malformed"},
      {"f 1/ 2/ 3/", "'1/' is malformed"},
      {"f 1// 2 3", "'1//' is malformed"},
      {"f 1/x 2 3", "'1/x' is malformed"},
      {"f 1/1/1/1 2 3", "'1/1/1/1' is malformed"},
      {"f +1 2 3", "'+1' is malformed"},
  };
  for (const auto& [face, what] : bad) {
    INFO(face);
    const std::string err = load_error(dir.write("bad.obj", five + face + "\n"));
    CHECK_THAT(err, Catch::Contains("bad.obj: line 6: ") && Catch::Contains(what));
    CHECK(err.find('\n') == std::string::npos);
  }
  // A forward reference that the rest of the file never defines names its own line.
  CHECK_THAT(load_error(dir.write("fwd.obj", five + "f 1 2 9\nv 1 0 1\nf 1 2 3\n")),
             Catch::Contains("fwd.obj: line 6: face refers to vertex 9 but only 6 are defined"));
}

TEST_CASE("OBJ: malformed numbers in v lines name file and line", "[datasets][obj]") {
  TempDir dir;
  const std::pair<const char*, const char*> bad[] = {
      {"v 3.1+e2 0 0", "'3.1+e2' is not a number"},  // OpenMesh skipped such lines silently
      {"v 1.2.3 0 0", "'1.2.3' is not a number"},
      {"v 0x10 0 0", "'0x10' is not a number"},
      {"v 1,5 0 0", "'1,5' is not a number"},
      {"v 0 0 0 1 nan?", "'nan?' is not a number"},
      {"v 1 2", "this one has 2 numbers"},
      {"v", "this one has 0 numbers"},
      {"v 1 2 3 1 0", "this one has 5 numbers"},
      {"v 1 2 3 1 0 0 0 0", "this one has 8 numbers"},
  };
  for (const auto& [line, what] : bad) {
    INFO(line);
    const std::string err = load_error(dir.write("num.obj", std::string("v 0 0 0\n") + line + "\nv 0 1 0\nf 1 2 3\n"));
    CHECK_THAT(err, Catch::Contains("num.obj: line 2: ") && Catch::Contains(what));
  }
  // Colours after x y z (r g b, r g b a) and a leading '+' are accepted.
  const Scene s = load_scene(dir.write("rgb.obj", "v 0 0 0 1 0 0\nv +1 0 0 0 1 0 1\nv 0 1 0 0.5\nf 1 2 3\n"), true);
  CHECK(s.triangles[0].v1 == Vec3(1, 0, 0));
}

TEST_CASE("OBJ: other statements and comments ignored; CRLF and tabs are blanks; backslash continues a line",
          "[datasets][obj]") {
  TempDir dir;
  const std::string obj =
      "\xEF\xBB\xBF# a byte order mark, then a comment that ends in a backslash \\\r\n"  // 1
      "mtllib scene.mtl\r\n"                                                           // 2
      "o thing\r\n"                                                                     // 3
      "v\t0 0 0\r\n"                                                                    // 4
      "v 1 \\\r\n"                                                                      // 5
      "  0 0\r\n"                                                                       // 6
      "vt 0 0\r\nvn 0 0 1\r\nvp 0.5\r\n"                                                // 7-9
      "g a b\r\ns 1\r\nusemtl m\r\n"                                                    // 10-12
      "v 0 1 0 # the third vertex\r\n"                                                  // 13
      "l 1 2\r\np 1\r\ncstype bezier\r\n"                                               // 14-16
      "\r\n \t \r\n"                                                                    // 17-18
      "f\t1 2 \\\r\n"                                                                   // 19
      " 3 # fanned after the continuation\r\n"                                          // 20
      "s off\r\n";                                                                      // 21
  const Scene s = load_scene(dir.write("statements.obj", obj), true);
  REQUIRE(s.triangle_count() == 1);  // OpenMesh's reader did not join the lines: no faces
  CHECK(s.triangles[0].v0 == Vec3(0, 0, 0));
  CHECK(s.triangles[0].v1 == Vec3(1, 0, 0));
  CHECK(s.triangles[0].v2 == Vec3(0, 1, 0));
  // Joined lines still count: the next statement is line 22.
  CHECK_THAT(load_error(dir.write("count.obj", obj + "f 1 2 4\r\n")),
             Catch::Contains("count.obj: line 22: face refers to vertex 4 but only 3 are defined"));
  // A file of only vertices and other statements has no faces, as in every format.
  CHECK_THAT(load_error(dir.write("none.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nl 1 2 3\n")),
             Catch::Contains("none.obj: has no faces"));
}

TEST_CASE("procedural scenes: counts, determinism, parameters", "[datasets][proc]") {
  const std::pair<const char*, uint32_t> expected[] = {
      {"proc:grid", 12000},          {"proc:grid:n=3", 324},
      {"proc:random", 10000},        {"proc:random:n=500,seed=7,size=0.1", 500},
      {"proc:teapot_in_stadium", 20012}, {"proc:teapot_in_stadium:n=10,scale=50", 212},
      {"proc:single", 1},            {"proc:empty", 0},
      {"proc:sphere", 5120},         {"proc:sphere:n=0", 20},
      {"proc:identical:n=7", 7},     {"proc:coincident", 1000},
      {"proc:degenerate:n=11", 11},  {"proc:needles", 1000},
      {"proc:flat:n=50", 50},        {"proc:soup", 2048}};
  for (const auto& [arg, count] : expected) {
    INFO(arg);
    Scene a = load_scene(arg, true), b = load_scene(arg, true);
    CHECK(a.name == arg);
    CHECK(a.triangle_count() == count);
    CHECK(a.excluded.empty());
    CHECK(scene_hash(a) == scene_hash(b));
  }
  CHECK(scene_hash(load_scene("proc:random:seed=1", true)) != scene_hash(load_scene("proc:random:seed=2", true)));
  // Pathological shapes are what they claim to be.
  Scene c = load_scene("proc:coincident:n=100", true);
  for (const Triangle& t : c.triangles) CHECK(t.centroid() == Vec3(0.f));
  Scene d = load_scene("proc:degenerate:n=100", true);
  for (const Triangle& t : d.triangles) CHECK(length(cross(t.v1 - t.v0, t.v2 - t.v0)) == 0.f);
  Scene nm = load_scene("proc:nan_mixed", true);
  CHECK(nm.triangle_count() == 1280);
  CHECK(nm.excluded.size() == 183 + 117 - 17);  // i % 7 == 0 or i % 11 == 0, i < 1280
  CHECK(load_scene("proc:flat", true).bounds().extent().z == 0.f);
  Scene big = load_scene("proc:teapot_in_stadium", true);
  CHECK(big.bounds() == Aabb{Vec3(-1000.f), Vec3(1000.f)});

  CHECK_THAT(load_error("proc:nope"), Catch::Contains("nope") && Catch::Contains("grid"));
  CHECK_THAT(load_error("proc:grid:m=3"), Catch::Contains("'m'") && Catch::Contains("n"));
  CHECK_THAT(load_error("proc:grid:n=0"), Catch::Contains("n=0") && Catch::Contains("1..100"));
  CHECK_THAT(load_error("proc:grid:n=abc"), Catch::Contains("n=abc"));
  CHECK_THAT(load_error("proc:random:size=-1"), Catch::Contains("size=-1"));
  CHECK_THAT(load_error("proc:random:n"), Catch::Contains("'n'"));
  CHECK_THAT(load_error("proc:single:n=1"), Catch::Contains("no parameters"));
}

TEST_CASE("proc:random and proc:flat are their documented SplitMix64 sequences on any compiler",
          "[datasets][proc]") {
  // The generator's definition, written out independently: SplitMix64 (Vigna), 24-bit
  // uniforms, per triangle a center then three vertex offsets, each Vec3 drawn z, y, x
  // (flat: center x, y, then per vertex offset y, x). A build whose compiler changed the
  // draw order would give other scenes, other hashes, and results nobody can compare.
  uint64_t state = 7;
  auto next = [&] {
    uint64_t z = (state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  };
  auto uniform = [&](float lo, float hi) { return lo + (hi - lo) * (float(next() >> 40) * 0x1p-24f); };
  auto zyx = [&](float lo, float hi) {
    const float z = uniform(lo, hi), y = uniform(lo, hi), x = uniform(lo, hi);
    return Vec3(x, y, z);
  };
  const Scene r = load_scene("proc:random:n=3,seed=7,size=0.25", true);
  for (const Triangle& t : r.triangles) {
    const Vec3 c = zyx(0.f, 1.f);
    for (const Vec3* v : {&t.v0, &t.v1, &t.v2}) CHECK(*v == c + zyx(-0.25f, 0.25f));
  }
  state = 7;
  const Scene f = load_scene("proc:flat:n=3,seed=7,size=0.25", true);
  for (const Triangle& t : f.triangles) {
    const float cx = uniform(0.f, 1.f), cy = uniform(0.f, 1.f);
    for (const Vec3* v : {&t.v0, &t.v1, &t.v2}) {
      const float dy = uniform(-0.25f, 0.25f), dx = uniform(-0.25f, 0.25f);
      CHECK(*v == Vec3(cx + dx, cy + dy, 0.f));
    }
  }
}

TEST_CASE("scene hash: hand-computed values and a reference implementation", "[datasets][hash]") {
  // FNV-1a 64: h0 = 0xcbf29ce484222325, for each byte b: h = (h ^ b) * 0x100000001b3 (mod 2^64).
  //
  // Empty scene: no bytes, so the hash is the offset basis itself.
  Scene empty;
  CHECK(scene_hash(empty) == 0xcbf29ce484222325ull);
  CHECK(hash_hex(scene_hash(empty)) == "cbf29ce484222325");
  //
  // One triangle with all nine coordinates +0.0f: 36 bytes, all 0x00. XOR with 0 is
  // the identity, so every byte only multiplies: h = basis * p^36 mod 2^64, p = 0x100000001b3.
  // Computed in 64-bit steps, one float (4 bytes, a factor p^4) at a time:
  //   p^4 mod 2^64                = 0x9ffaac085635bc91
  //   after float 1 (v0.x)  basis*p^4  = 0x4d25767f9dce13f5
  //   after float 2 (v0.y)  basis*p^8  = 0xa8c7f832281a39c5
  //   after float 3 (v0.z)  basis*p^12 = 0x5467b0da1d106495
  //   after float 4 (v1.x)  basis*p^16 = 0x88201fb960ff6465
  //   after float 5 (v1.y)  basis*p^20 = 0xee85fafd354b0935
  //   after float 6 (v1.z)  basis*p^24 = 0x81d23fd7003c2305
  //   after float 7 (v2.x)  basis*p^28 = 0x17d9c15239d081d5
  //   after float 8 (v2.y)  basis*p^32 = 0x0c8210784d8af5a5
  //   after float 9 (v2.z)  basis*p^36 = 0x943cf28841434e75   (p^36 mod 2^64 = 0x571fdafdd58e4511)
  Scene zero;
  zero.triangles.push_back({});
  CHECK(scene_hash(zero) == 0x943cf28841434e75ull);
  CHECK(0xcbf29ce484222325ull * 0x571fdafdd58e4511ull == 0x943cf28841434e75ull);  // the last line, checked

  // proc:single, (0,0,0) (1,0,0) (0,1,0): 1.0f is 0x3f800000, bytes 00 00 80 3f.
  Scene single = load_scene("proc:single", true);
  CHECK(scene_hash(single) == reference_hash({0, 0, 0, 1, 0, 0, 0, 1, 0}));
  CHECK(scene_hash(single) == 0x1d3535e07c06fa35ull);
  // Excluded triangles count too: the hash is of the file, not of what gets built.
  Scene nan = load_scene(kCorpus + "/nan_coords.off", true);
  std::vector<float> floats;
  for (const Triangle& t : nan.triangles)
    for (Vec3 v : {t.v0, t.v1, t.v2}) floats.insert(floats.end(), {v.x, v.y, v.z});
  CHECK(scene_hash(nan) == reference_hash(floats));
}

TEST_CASE("modifiers: @subdiv counts, parse errors, @lod", "[datasets][subdiv]") {
  CHECK(load_scene("proc:sphere:n=1@subdiv=2", true).triangle_count() == 80 * 16);
  CHECK(load_scene("proc:grid:n=2@subdiv=1", true).triangle_count() == 96 * 4);
  // Non-manifold input: every face is kept and subdivided.
  Scene id = load_scene("proc:identical:n=5@subdiv=2", true);
  CHECK(id.triangle_count() == 5 * 16);
  CHECK(id.excluded.empty());
  Scene deg = load_scene("proc:degenerate:n=6@subdiv=1", true);
  CHECK(deg.triangle_count() == 24);
  Scene nan = load_scene(kCorpus + "/nan_coords.off@subdiv=1", true);
  CHECK(nan.triangle_count() == 32);
  CHECK(nan.excluded.size() == 16);  // a NaN stays inside the faces it came from
  Scene s0 = load_scene("proc:sphere:n=1@subdiv=0", true);
  CHECK(s0.triangle_count() == 80);
  CHECK(s0.name == "proc:sphere:n=1@subdiv=0");
  CHECK(scene_hash(load_scene("proc:sphere:n=2@subdiv=1", true)) ==
        scene_hash(load_scene("proc:sphere:n=2@subdiv=1", true)));

  Scene sc = load_scene("proc:single@scale=2@translate=1", true);  // applied in order
  CHECK(sc.triangles[0].v1 == Vec3(3, 1, 1));
  CHECK(load_scene("proc:sphere:n=3@scale=1e18", true).bounds().max.x == 1e18f);
  CHECK_THAT(load_error("proc:single@scale=0"), Catch::Contains("@scale=0"));
  CHECK_THAT(load_error("proc:single@scale=1e39"), Catch::Contains("@scale=1e39"));
  CHECK_THAT(load_error("proc:single@translate=nan"), Catch::Contains("@translate=nan"));
  CHECK_THAT(load_error("proc:single@subdiv=7"), Catch::Contains("@subdiv=7") && Catch::Contains("0..6"));
  CHECK_THAT(load_error("proc:single@subdiv=x"), Catch::Contains("@subdiv=x"));
  CHECK_THAT(load_error("proc:single@bogus=1"), Catch::Contains("@bogus"));
  CHECK_THAT(load_error("proc:single@lod=0"), Catch::Contains("@lod=0"));  // @lod itself: tests/test_lod_advise.cpp
  CHECK_THAT(load_error("proc:single@lod=2"), Catch::Contains("@lod=2"));
}

TEST_CASE("@subdiv results are cached and read back identically", "[datasets][subdiv]") {
  TempDir dir;
  const char* old = std::getenv("BVHLAB_CACHE_DIR");
  const std::optional<std::string> saved = old ? std::optional<std::string>(old) : std::nullopt;
  ::setenv("BVHLAB_CACHE_DIR", dir.path.c_str(), 1);
  const std::string arg = "proc:sphere:n=6@subdiv=2";  // 81,920 x 16 = 1,310,720 triangles: cached
  Scene a = load_scene(arg, true);
  size_t files = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir.path)) files += e.path().extension() == ".tris";
  Scene b = load_scene(arg, true);
  if (saved) ::setenv("BVHLAB_CACHE_DIR", saved->c_str(), 1); else ::unsetenv("BVHLAB_CACHE_DIR");
  CHECK(files == 1);
  CHECK(a.triangle_count() == 1310720);
  CHECK(b.triangle_count() == a.triangle_count());
  CHECK(scene_hash(a) == scene_hash(b));  // a was computed (the cache was empty), b read back
}

TEST_CASE("refined_elephant@subdiv=2 has 1,422,848 triangles", "[datasets][subdiv]") {
  if (!have_cgal()) { WARN("libcgal-demo not installed; skipped"); return; }
  Scene s = load_scene("cgal:refined_elephant@subdiv=2", true);
  CHECK(s.triangle_count() == 1422848);
  CHECK(s.excluded.empty());
}

TEST_CASE("refined_elephant@subdiv=3 has 5,691,392 triangles", "[datasets][subdiv][slow]") {
  if (!have_cgal()) { WARN("libcgal-demo not installed; skipped"); return; }
  Scene s = load_scene("cgal:refined_elephant@subdiv=3", true);
  CHECK(s.triangle_count() == 5691392);
}

TEST_CASE("cache_dir follows BVHLAB_CACHE_DIR, XDG_CACHE_HOME, HOME", "[datasets]") {
  auto save = [](const char* n) {
    const char* v = std::getenv(n);
    return v ? std::optional<std::string>(v) : std::nullopt;
  };
  auto restore = [](const char* n, const std::optional<std::string>& v) {
    if (v) ::setenv(n, v->c_str(), 1); else ::unsetenv(n);
  };
  const auto b = save("BVHLAB_CACHE_DIR"), x = save("XDG_CACHE_HOME"), h = save("HOME");
  ::setenv("BVHLAB_CACHE_DIR", "/c", 1);
  ::setenv("XDG_CACHE_HOME", "/x", 1);
  ::setenv("HOME", "/h", 1);
  CHECK(cache_dir() == "/c");
  ::unsetenv("BVHLAB_CACHE_DIR");
  CHECK(cache_dir() == "/x/bvhlab");
  ::unsetenv("XDG_CACHE_HOME");
  CHECK(cache_dir() == "/h/.cache/bvhlab");
  ::unsetenv("HOME");
  CHECK(cache_dir() == "/tmp/bvhlab-cache");
  restore("BVHLAB_CACHE_DIR", b);
  restore("XDG_CACHE_HOME", x);
  restore("HOME", h);
}

}  // namespace test_datasets_cases
