// Malformed inputs (issue 6): a few thousand files mutated from real ones with a fixed
// seed (byte and bit flips, truncations, duplicated and removed lines, huge numbers)
// go through the mesh loaders (.off .obj .ply .stl .om) and the tree reader. Each must
// end in success or an InputError, within a time limit; under the asan preset,
// AddressSanitizer and UBSan check the rest. The mutation style follows classic
// mutational fuzzing (Miller, Fredriksen, So 1990, "An empirical study of the
// reliability of UNIX utilities"; AFL's havoc stage), deterministic here.
//
// Seeds: every file of tests/corpus, two real meshes (cgal:blob, cgal:elephant)
// written by OpenMesh in every format (text and binary where the format has both),
// the libcgal-demo PLY and STL files, and real tree files.
#include <catch2/catch.hpp>

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/PolyMesh_ArrayKernelT.hh>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>

#include "builders/builder.hpp"
#include "core/check_tree.hpp"
#include "core/error.hpp"
#include "core/executor.hpp"
#include "core/tree_io.hpp"
#include "datasets/scenes.hpp"
#include "experiments/runner.hpp"
#include "tests/cli_helpers.hpp"
#include "traversal/traverse.hpp"

// Each test file's names live in a namespace of their own, so that the files can be
// compiled together (tests/CMakeLists.txt: a unity build).
namespace test_fuzz_cases {

using namespace bvhlab;
namespace fs = std::filesystem;

namespace {

using FuzzRng = std::mt19937_64;  // fully specified by the standard: the same files everywhere (not bvhlab::Rng)

#ifdef BVHLAB_SANITIZED
constexpr int kMutantsPerSeed = 40;
#else
constexpr int kMutantsPerSeed = 110;
#endif
// A loader's own deadline for an OpenMesh read is 10 s (datasets/mesh_file.cpp); more
// than that is a hang the deadline failed to catch.
constexpr double kMaxSecondsPerFile = 15.0;

uint64_t pick(FuzzRng& rng, uint64_t n) { return n ? std::uniform_int_distribution<uint64_t>(0, n - 1)(rng) : 0; }

bool looks_binary(const std::string& s) {
  return std::memchr(s.data(), '\0', std::min<size_t>(s.size(), 4096)) != nullptr;
}

std::vector<std::string> split_lines(const std::string& s) {
  std::vector<std::string> v;
  size_t a = 0;
  while (a < s.size()) {
    size_t b = s.find('\n', a);
    if (b == std::string::npos) b = s.size() - 1;
    v.push_back(s.substr(a, b - a + 1));
    a = b + 1;
  }
  return v;
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& l : v) s += l;
  return s;
}

const char* const kHugeTokens[] = {"4294967295", "4294967296", "18446744073709551616", "2147483648", "-1",
                                   "-2147483649", "1e39", "-1e39", "1e-50", "1e308", "nan", "-inf",
                                   "999999999999999999999999999999", "0x7fffffff", "3.4028236e38", ""};
const uint32_t kHugeWords[] = {0xffffffffu, 0x7fffffffu, 0x80000000u, 0x7f800000u /* inf */, 0x7fc00000u /* nan */,
                               0x10000000u, 0u};

// One mutant of `s`: one to four stacked mutations, the kinds chosen by the seed.
std::string mutate(const std::string& s, FuzzRng& rng) {
  std::string m = s;
  const bool text = !looks_binary(s);
  const int rounds = 1 + int(pick(rng, 4));
  for (int r = 0; r < rounds; ++r) {
    if (m.empty()) m = "\n";
    switch (pick(rng, text ? 9 : 6)) {
      case 0:  // random bytes
        for (uint64_t k = 0, n = 1 + pick(rng, 8); k < n; ++k) m[pick(rng, m.size())] = char(pick(rng, 256));
        break;
      case 1:  // a bit flip
        m[pick(rng, m.size())] ^= char(1u << pick(rng, 8));
        break;
      case 2:  // truncation
        m.resize(pick(rng, m.size()));
        break;
      case 3: {  // a huge 32-bit word at an aligned offset (counts, indices, floats)
        if (m.size() < 4) break;
        const uint32_t w = kHugeWords[pick(rng, std::size(kHugeWords))];
        std::memcpy(&m[pick(rng, m.size() / 4) * 4], &w, 4);
        break;
      }
      case 4: {  // a chunk copied elsewhere
        const size_t a = pick(rng, m.size()), n = std::min<size_t>(m.size() - a, 1 + pick(rng, 64));
        m.insert(pick(rng, m.size()), m.substr(a, n));
        break;
      }
      case 5: {  // a chunk removed
        const size_t a = pick(rng, m.size());
        m.erase(a, std::min<size_t>(m.size() - a, 1 + pick(rng, 64)));
        break;
      }
      case 6: {  // a line duplicated
        auto lines = split_lines(m);
        const size_t i = pick(rng, lines.size());
        lines.insert(lines.begin() + pick(rng, lines.size()), lines[i]);
        m = join(lines);
        break;
      }
      case 7: {  // a line removed
        auto lines = split_lines(m);
        if (!lines.empty()) lines.erase(lines.begin() + pick(rng, lines.size()));
        m = join(lines);
        break;
      }
      default: {  // a number replaced by a huge, negative or non-finite one
        std::vector<std::pair<size_t, size_t>> nums;  // [start, end) of digit runs
        for (size_t i = 0; i < m.size();) {
          if (std::isdigit(static_cast<unsigned char>(m[i]))) {
            size_t j = i;
            while (j < m.size() && (std::isdigit(static_cast<unsigned char>(m[j])) || m[j] == '.')) ++j;
            nums.push_back({i, j});
            i = j;
          } else {
            ++i;
          }
        }
        if (nums.empty()) break;
        const auto [a, b] = nums[pick(rng, nums.size())];
        m.replace(a, b - a, kHugeTokens[pick(rng, std::size(kHugeTokens))]);
        break;
      }
    }
  }
  return m;
}

struct Seed {
  std::string name;  // file name, its extension picks the loader
  std::string bytes;
};

void write(const fs::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), std::streamsize(bytes.size()));
}

// `scene` written by OpenMesh as `name` (its extension picks the writer).
Seed written_by_openmesh(const Scene& scene, const fs::path& dir, const std::string& name, bool binary) {
  OpenMesh::PolyMesh_ArrayKernelT<> m;
  for (const Triangle& t : scene.triangles) {
    auto a = m.add_vertex({t.v0.x, t.v0.y, t.v0.z}), b = m.add_vertex({t.v1.x, t.v1.y, t.v1.z}),
         c = m.add_vertex({t.v2.x, t.v2.y, t.v2.z});
    m.add_face(a, b, c);
  }
  const fs::path p = dir / name;
  OpenMesh::IO::Options opt;
  if (binary) opt += OpenMesh::IO::Options::Binary;
  REQUIRE(OpenMesh::IO::write_mesh(m, p.string(), opt));
  // Every seed must itself load, or its mutants test nothing but rejection.
  const Scene back = load_mesh_file(p.string());
  REQUIRE(back.triangle_count() == scene.triangle_count());
  return {name, bvhlab::test::slurp(p.string())};
}

std::vector<Seed> mesh_seeds(const fs::path& dir) {
  std::vector<Seed> v;
  for (const auto& e : fs::directory_iterator(BVHLAB_CORPUS_DIR))
    if (e.is_regular_file()) v.push_back({e.path().filename().string(), bvhlab::test::slurp(e.path().string())});
  for (const char* mesh : {"blob", "elephant"}) {
    const Scene s = load_scene(std::string("cgal:") + mesh, true);
    const std::string base = mesh;
    v.push_back({base + ".off", bvhlab::test::slurp(cache_dir() + "/cgal-meshes/" + base + ".off")});
    // No binary OFF from OpenMesh: it writes host (little-endian) order, even with
    // Options::MSB, and the loader reads Geomview's big-endian binary OFF, so such a
    // file is (rightly) rejected; the corpus' own files cover binary OFF headers.
    v.push_back(written_by_openmesh(s, dir, base + ".obj", false));
    v.push_back(written_by_openmesh(s, dir, base + ".ply", false));
    v.push_back(written_by_openmesh(s, dir, base + "_bin.ply", true));
    v.push_back(written_by_openmesh(s, dir, base + ".stl", false));
    v.push_back(written_by_openmesh(s, dir, base + "_bin.stl", true));
    v.push_back(written_by_openmesh(s, dir, base + ".om", true));
  }
  for (const char* f : {"colored_tetra.ply", "sphere.ply", "sphere.stl"}) {
    const fs::path p = fs::path(cache_dir()) / "cgal-meshes" / f;
    if (fs::exists(p)) v.push_back({f, bvhlab::test::slurp(p.string())});
  }
  std::sort(v.begin(), v.end(), [](const Seed& a, const Seed& b) { return a.name < b.name; });  // fixed order
  return v;
}

}  // namespace

TEST_CASE("fuzz: mutated mesh files load or fail with an InputError", "[fuzz]") {
  const fs::path dir = bvhlab::test::scratch_dir("fuzz_mesh");
  const std::vector<Seed> seeds = mesh_seeds(dir);
  REQUIRE(seeds.size() >= 30);
  FuzzRng rng(0x62766c6675a7a001ull);
  uint64_t files = 0, loaded = 0, rejected = 0;
  double worst = 0.0;
  std::string worst_name;
  const auto t_all = std::chrono::steady_clock::now();
  for (const Seed& seed : seeds) {
    for (int k = 0; k < kMutantsPerSeed; ++k) {
      const std::string bytes = mutate(seed.bytes, rng);
      const std::string name = std::to_string(k) + "_" + seed.name;
      const fs::path p = dir / name;
      write(p, bytes);
      INFO("mutant " << name << " of " << seed.name << " (" << bytes.size() << " bytes), kept at " << p);
      const auto t0 = std::chrono::steady_clock::now();
      try {
        const Scene s = load_mesh_file(p.string());
        ++loaded;
        // A loaded scene keeps docs/scenes.md's promises: non-finite triangles are
        // marked excluded, nothing else is.
        std::vector<uint32_t> excluded;
        for (uint32_t i = 0; i < s.triangle_count(); ++i) {
          const Triangle& t = s.triangles[i];
          if (!is_finite(t.v0) || !is_finite(t.v1) || !is_finite(t.v2)) excluded.push_back(i);
        }
        REQUIRE(s.excluded == excluded);
      } catch (const InputError& e) {
        ++rejected;
        const std::string msg = e.what();
        CHECK(!msg.empty());
        CHECK(msg.find('\n') == std::string::npos);  // one line
      }
      const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      CHECK(secs < kMaxSecondsPerFile);
      if (secs > worst) worst = secs, worst_name = name;
      ++files;
      fs::remove(p);  // only a failing mutant stays behind (REQUIRE/exception ends the loop first)
    }
  }
  const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_all).count();
  std::printf("fuzz meshes: %llu files (%llu loaded, %llu rejected) from %zu seeds in %.1f s, slowest %.2f s (%s)\n",
              (unsigned long long)files, (unsigned long long)loaded, (unsigned long long)rejected, seeds.size(), total,
              worst, worst_name.c_str());
  CHECK(files == seeds.size() * kMutantsPerSeed);
  CHECK(rejected > 0);
  CHECK(loaded > 0);
}

TEST_CASE("fuzz: mutated tree files decode or fail with an InputError; decoded ones check without crashing",
          "[fuzz]") {
  const fs::path dir = bvhlab::test::scratch_dir("fuzz_tree");
  struct TreeSeed {
    Scene scene;
    std::string bytes;
  };
  std::vector<TreeSeed> seeds;
  for (const auto& [scene_name, pipeline] : std::vector<std::pair<std::string, std::string>>{
           {"cgal:blob", "binned_sah"}, {"proc:single", "median"}, {"proc:soup", "embree_high"},
           {"proc:nan_mixed", "lbvh+treelet"}}) {
    Scene s = load_scene(scene_name, true);
    Executor exec(2);
    const Pipeline p = Pipeline::parse(pipeline);
    const Tree t = p.run(s, make_build_input(s), exec);
    const fs::path f = dir / "seed.bvh";
    write_file_atomic(f.string(), encode_tree(t, s.triangle_count(), scene_hash(s)));
    seeds.push_back({std::move(s), bvhlab::test::slurp(f.string())});  // a real file, as written
  }
  FuzzRng rng(0x62766c7472656501ull);
#ifdef BVHLAB_SANITIZED
  const int per_seed = 150;
#else
  const int per_seed = 500;
#endif
  uint64_t decoded = 0, rejected = 0, valid = 0;
  const auto t_all = std::chrono::steady_clock::now();
  for (const TreeSeed& seed : seeds) {
    for (int k = 0; k < per_seed; ++k) {
      const std::string bytes = mutate(seed.bytes, rng);
      INFO("tree mutant " << k << " of " << seed.scene.name);
      const auto t0 = std::chrono::steady_clock::now();
      try {
        // Every tenth through the file path, the rest in memory.
        TreeFile f;
        if (k % 10 == 0) {
          const fs::path p = dir / "mutant.bvh";
          write(p, bytes);
          f = read_tree(p.string());
        } else {
          f = decode_tree(bytes, "mutant");
        }
        ++decoded;
        // A decoded file is canonical: it encodes back to the same bytes.
        CHECK(encode_tree(f.tree, f.triangle_count, f.scene_hash) == bytes);
        expect_tree_matches(f, seed.scene, "mutant");  // InputError when the header no longer matches
        // A hostile tree that got this far reaches check_tree, and through it the
        // traversal: neither may crash or loop, whatever the nodes say.
        if (check_tree(f.tree, seed.scene).empty()) {
          ++valid;
          const Traverser trav(f.tree, seed.scene);
          Ray r;
          r.org = seed.scene.bounds().center() + Vec3{0, 0, 10};
          r.dir = {0.01f, 0.02f, -1};
          (void)trav.closest_hit(r);
        }
      } catch (const InputError& e) {
        ++rejected;
        CHECK(std::string(e.what()).find('\n') == std::string::npos);
      }
      CHECK(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < kMaxSecondsPerFile);
    }
  }
  const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_all).count();
  std::printf("fuzz trees: %d mutants (%llu decoded, %llu of them valid trees, %llu rejected) in %.1f s\n",
              int(seeds.size()) * per_seed, (unsigned long long)decoded, (unsigned long long)valid,
              (unsigned long long)rejected, total);
  CHECK(rejected > 0);
  CHECK(decoded > 0);
}

namespace {

// Every value a field of an experiment file might wrongly hold.
std::vector<Json> wrong_values() {
  return {Json("yes"), Json(-1), Json(0), Json(1e30), Json(100000), Json(2.5), Json(true), Json(nullptr),
          Json::array(), Json::object(), Json::array({Json::array({1})}), Json::array({-1}), Json::array({100000}),
          Json::array({"nosuch"}), Json(18446744073709551615ull)};
}

// Calls f on every (container, key) of a JSON tree, objects by key, arrays by index.
void each_slot(Json& j, const std::function<void(Json&)>& f) {
  f(j);
  if (j.is_object() || j.is_array())
    for (auto& v : j) each_slot(v, f);
}

}  // namespace

TEST_CASE("fuzz: experiment files with wrong types and out-of-range values load or fail with an InputError",
          "[fuzz][experiments]") {
  // Every field of every file in experiments/configs replaced by each wrong value in
  // turn, and removed; then byte-level mutants of the text. load_experiment must give
  // a list of configurations or an InputError: never another exception, never a crash.
  const std::string d = test::scratch_dir("fuzz_experiments");
  int files = 0, ok = 0, refused = 0;
  auto try_load = [&](const std::string& text, const std::string& what) {
    const std::string path = d + "/mutant.json";
    std::ofstream(path) << text;
    ++files;
    try {
      const Experiment e = load_experiment(path);
      for (const RunConfig& c : e.runs) {
        CHECK(c.threads <= kMaxThreads);
        CHECK(c.runs >= 1);
      }
      ++ok;
    } catch (const InputError& err) {
      INFO(what << ": " << err.what());
      CHECK(std::string(err.what()).find('\n') == std::string::npos);
      ++refused;
    } catch (const std::exception& err) {
      FAIL(what << ": not an InputError: " << err.what());
    }
  };
  FuzzRng rng(2026);
  for (const auto& entry : fs::directory_iterator(BVHLAB_SOURCE_DIR "/experiments/configs")) {
    const std::string original = test::slurp(entry.path().string());
    const Json base = Json::parse(original);
    // Structured: each slot of the tree, each wrong value; each object key removed.
    size_t slots = 0;
    Json probe = base;
    each_slot(probe, [&](Json&) { ++slots; });
    for (size_t k = 1; k < slots; ++k)  // slot 0 is the whole file
      for (const Json& bad : wrong_values()) {
        Json m = base;
        size_t i = 0;
        each_slot(m, [&](Json& slot) {
          if (i++ == k) slot = bad;
        });
        try_load(m.dump(), entry.path().filename().string() + " slot " + std::to_string(k) + " = " + bad.dump());
      }
    for (auto it = base.begin(); it != base.end(); ++it) {
      Json m = base;
      m.erase(it.key());
      try_load(m.dump(), entry.path().filename().string() + " without " + it.key());
    }
    // Bytes: truncations and flips of the text.
    for (int r = 0; r < 20; ++r) {
      std::string t = original;
      if (r % 2 == 0) t.resize(pick(rng, t.size()));
      else t[pick(rng, t.size())] = char(pick(rng, 256));
      try_load(t, entry.path().filename().string() + " byte mutant " + std::to_string(r));
    }
  }
  INFO(files << " files: " << ok << " loaded, " << refused << " refused");
  CHECK(files > 500);
  CHECK(refused > 0);
  CHECK(ok > 0);
}

}  // namespace test_fuzz_cases
