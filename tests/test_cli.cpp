// The command line as a user meets it: every mistake a new user made, each one line on
// stderr with exit 2 and no work done, plus --version, export and summary of one result.
#include <catch2/catch.hpp>

#include <algorithm>
#include <filesystem>
#include <map>

#include <nlohmann/json.hpp>

#include "measure/eval_options.hpp"
#include "tests/cli_helpers.hpp"

// Each test file's names live in a namespace of their own, so that the files can be
// compiled together (tests/CMakeLists.txt: a unity build).
namespace test_cli_cases {

using namespace bvhlab::test;
namespace fs = std::filesystem;

namespace {

bool one_error_line(const CmdResult& r) {
  return r.err.rfind("bvhlab: error: ", 0) == 0 && std::count(r.err.begin(), r.err.end(), '\n') == 1;
}

struct UsageCase {
  std::vector<std::string> args;
  const char* says;
};

// Each case: exit 2, one line with the prefix, saying what it should.
void expect_usage_errors(const std::vector<UsageCase>& cases) {
  for (const UsageCase& c : cases) {
    const CmdResult r = run_cmd(c.args);
    INFO(r.err);
    CHECK(r.code == 2);
    CHECK(one_error_line(r));
    CHECK(r.err.find(c.says) != std::string::npos);
  }
}

}  // namespace

TEST_CASE("cli: usage errors are one line with the prefix, exit 2", "[cli]") {
  expect_usage_errors({
      {{"bulid", "proc:single"}, "unknown command 'bulid' (did you mean 'build'?)"},
      {{"frobnicate"}, "unknown command 'frobnicate'"},
      {{"build"}, "SCENE is required (bvhlab build --help)"},
      {{"build", "proc:single", "--builder", "median", "--threads", "2000"}, "--threads"},
      {{"build", "proc:single", "--builder", "median", "--bogus"}, "--bogus"},
      // A mistyped option is named, not the required one it kept from being given.
      {{"build", "proc:single", "--buider", "lbvh"}, "unknown option '--buider' for bvhlab build (did you mean '--builder'?)"},
      {{"build", "proc:single", "--builder", "median", "--threads", "two"}, "'two' is not a whole number from 0 to 1024"},
      {{"build", "proc:single", "--builder", "binned_sah "}, "pipeline 'binned_sah ': spaces are not allowed"},
      {{"eval", "proc:single", "--tree", "x.bvh", "--ct", "-1"}, "--ct"},
      // CLI11's Range lets NaN through (it compares false with both bounds); ours does not.
      {{"eval", "proc:single", "--tree", "x.bvh", "--ct", "nan"}, "--ct: Value nan not in range"},
      {{"eval", "proc:single", "--tree", "x.bvh", "--ci", "nan"}, "--ci: Value nan not in range"},
  });
  const CmdResult v = run_cmd({"--version"});
  CHECK(v.code == 0);
  CHECK(v.out.rfind("bvhlab ", 0) == 0);
}

TEST_CASE("cli: output paths are checked before the work", "[cli]") {
  const std::string d = scratch_dir("cli_outputs");
  expect_usage_errors({
      // Ten builds of a 1.4M-triangle mesh would run before today's error.
      {{"build", "cgal:refined_elephant@subdiv=2", "--builder", "sweep_sah", "--runs", "10", "--json", "/proc/x.json"},
       "--json /proc/x.json: cannot write"},
      {{"build", "proc:single", "--builder", "median", "--tree", d}, "is a directory; --tree names a file"},
      {{"build", "proc:single", "--builder", "median", "--json", d + "/no/such/dir/x.json"}, "no directory"},
      {{"stress", "--scene", "proc:single", "--markdown", d}, "is a directory"},
      {{"advise", "proc:single", "--rays", "10", "--json", "/proc/a.json"}, "cannot write"},
      {{"export", "proc:single", "--out", d}, "is a directory"},
      // Directory options: created with their parents later, so the nearest existing
      // one must be writable now (plot --out /proc/figs was a Python traceback).
      {{"plot", "x.json", "--out", "/proc/figs"}, "--out /proc/figs: cannot write in /proc"},
      {{"plot", "x.json", "--out", "/proc/figs/a/b"}, "--out /proc/figs/a/b: cannot write in /proc"},
      {{"eval", "proc:single", "--tree", "x.bvh", "--heatmap", "/proc/hm"}, "--heatmap /proc/hm: cannot write"},
      {{"run", "x.json", "--out", "/proc/run"}, "--out /proc/run: cannot write"},
  });
  // plot --out onto a file: a usage error, not a Python traceback.
  const std::string file = d + "/a_file";
  std::ofstream(file) << "x";
  const CmdResult p = run_cmd({"plot", "x.json", "--out", file});
  CHECK(p.code == 2);
  CHECK(one_error_line(p));
  CHECK(p.err.find("is not a directory") != std::string::npos);
}

TEST_CASE("cli: a directory given where a file goes, and a scene stress cannot resolve", "[cli]") {
  const std::string d = scratch_dir("cli_dirs");
  const CmdResult t = run_cmd({"check", "proc:single", "--tree", d});
  CHECK(t.code == 2);
  CHECK(t.err.find("is a directory, not a tree file") != std::string::npos);
  const CmdResult s = run_cmd({"summary", d});
  CHECK(s.code == 2);
  CHECK(s.err.find("is a directory, not a JSON file") != std::string::npos);
  // Was "clear-error ... 0 failures" with exit 0.
  const CmdResult st = run_cmd({"stress", "--scene", "cgal:bunyy"});
  CHECK(st.code == 2);
  CHECK(one_error_line(st));
  CHECK(st.err.find("cgal:bunyy") != std::string::npos);
}

TEST_CASE("cli: export writes the scene in bvhlab's order, reloading to the same hash", "[cli]") {
  const std::string d = scratch_dir("cli_export");
  for (const char* scene : {"cgal:bunny00", "proc:random:n=500", "proc:nan_mixed:n=1"}) {
    for (const char* ext : {".off", ".obj"}) {
      INFO(scene << " " << ext);
      const std::string out = d + "/scene" + ext;
      const CmdResult e = run_cmd({"export", scene, "--out", out, "--quiet"});
      INFO(e.err);
      REQUIRE(e.code == 0);
      const CmdResult a = run_cmd({"info", scene, "--json"});
      const CmdResult b = run_cmd({"info", out, "--json"});
      REQUIRE(a.code == 0);
      INFO(b.err);
      REQUIRE(b.code == 0);
      const auto ja = nlohmann::json::parse(a.out), jb = nlohmann::json::parse(b.out);
      CHECK(ja["hash"] == jb["hash"]);
      CHECK(ja["triangles"] == jb["triangles"]);
      CHECK(ja["excluded"] == jb["excluded"]);
    }
  }
  CHECK(run_cmd({"export", "proc:single", "--out", d + "/x.stl"}).code == 2);
}

TEST_CASE("cli: running out of memory names the stage, pipeline and scene, exit 1", "[cli]") {
#ifdef BVHLAB_SANITIZED
  SUCCEED("ASan reserves address space of its own: an address-space limit does not model memory there");
#else
  // 450 MB of address space: enough to load 2M random triangles, not to build over them.
  // One thread: a TBB worker started after the memory ran out fails inside oneTBB, where
  // its bad_alloc cannot reach bvhlab's handler and ends the process (std::terminate,
  // exit 134: seen once under a loaded ctest -j2); with no worker to start, the message
  // is bvhlab's every time.
  const CmdResult r = run_cmd({"-c", std::string("ulimit -v 450000; exec ") + BVHLAB_BINARY +
                                         " build proc:random:n=2000000 --builder binned_sah --threads 1 --quiet"},
                              "/bin/sh");
  INFO(r.err);
  CHECK(r.code == 1);
  CHECK(r.err.find("bvhlab: error: out of memory in stage binned_sah of binned_sah on proc:random:n=2000000") !=
        std::string::npos);
  CHECK(r.err.find("internal error") == std::string::npos);
#endif
}

TEST_CASE("cli: builders lists the layouts with their parameters, as text and JSON, and the ray sets", "[cli][layouts]") {
  const CmdResult t = run_cmd({"builders"});
  REQUIRE(t.code == 0);
  for (const char* name : {"layout  bvh2\n", "layout  bvh4\n", "layout  bvh8\n", "layout  bvh4q\n", "layout  bvh8q\n",
                           "layout  embree4\n", "layout  embree8\n"})
    CHECK(t.out.find(name) != std::string::npos);
  CHECK(t.out.find("range sah|greedy") != std::string::npos);
  const CmdResult j = run_cmd({"builders", "--json"});
  REQUIRE(j.code == 0);
  const nlohmann::json all = nlohmann::json::parse(j.out);
  for (const auto& s : all["stages"]) CHECK(s["kind"] != "layout");  // stages stay pipeline stages
  const auto& layouts = all["layouts"];
  std::map<std::string, nlohmann::json> by_name;
  for (const auto& l : layouts) by_name[l["name"].get<std::string>()] = l;
  REQUIRE(layouts.size() == 7);
  REQUIRE(by_name.size() == 7);
  auto params_of = [](const nlohmann::json& l) {
    std::map<std::string, nlohmann::json> p;
    for (const auto& q : l["params"]) p[q["name"].get<std::string>()] = q;
    return p;
  };
  // Embree's own wide trees: its quality, leaf limit (32) and SAH constants.
  for (unsigned w : {4u, 8u}) {
    const auto& l = by_name.at("embree" + std::to_string(w));
    INFO(l.dump());
    CHECK(l["kind"] == "layout");
    CHECK(l["width"] == w);
    auto p = params_of(l);
    REQUIRE(p.size() == 4);
    CHECK(p["quality"]["default"] == "medium");
    CHECK(p["quality"]["range"] == "medium|low|high");
    CHECK(p["max_leaf_size"]["range"] == "1..32");
  }
  CHECK(by_name.at("bvh2")["width"] == 2);
  CHECK(by_name.at("bvh2")["params"].empty());  // the binary tree as built: nothing to choose
  // The collapses and their quantized twins: the collapse's keys; leaves of packs of
  // four, or of indices, for the quantized ones.
  for (const char* name : {"bvh4", "bvh8", "bvh4q", "bvh8q"}) {
    const auto& l = by_name.at(name);
    INFO(l.dump());
    const bool quantized = std::string(name).back() == 'q';
    CHECK(l["kind"] == "layout");
    CHECK(l["width"] == (name[3] == '4' ? 4 : 8));
    CHECK_FALSE(l["summary"].get<std::string>().empty());
    auto p = params_of(l);
    REQUIRE(p.size() == 5);
    CHECK(p["collapse"]["type"] == "choice");
    CHECK(p["collapse"]["default"] == "sah");
    CHECK(p["collapse"]["range"] == "sah|greedy");
    CHECK(p["max_leaf_size"]["type"] == "integer");
    CHECK(p["max_leaf_size"]["range"] == "1..255");
    if (quantized) {
      CHECK(p["leaf"]["default"] == "pack");
      CHECK(p["leaf"]["range"] == "pack|index");
    } else {
      CHECK(p["pack"]["default"] == "4");
      CHECK(p["pack"]["range"] == "4|1");
    }
    CHECK(p["ct"]["type"] == "number");
    CHECK(p["ci"]["type"] == "number");
  }
  // Properties: Embree's wide trees are another library's, made from the scene alone.
  for (const auto& l : layouts) {
    const bool embree = l["name"].get<std::string>().rfind("embree", 0) == 0;
    CHECK(l["reference"] == embree);
    CHECK(l["from_scene"] == embree);
  }
  // The ray-set table: generation order, the query each is traced with, and the order
  // of tables and charts (plot's).
  const auto& sets = all["ray_sets"];
  REQUIRE(sets.size() == 5);
  const char* names[] = {"primary", "shadow", "diffuse", "ao", "random"};
  const char* queries[] = {"closest", "any", "closest", "any", "closest"};
  const int order[] = {0, 2, 1, 3, 4};
  for (size_t k = 0; k < 5; ++k) {
    INFO(sets[k].dump());
    CHECK(sets[k]["name"] == names[k]);
    CHECK(sets[k]["query"] == queries[k]);
    CHECK(sets[k]["needs_primary_hits"] == (k >= 1 && k <= 3));
    CHECK(sets[k]["uses_camera"] == (k != 4));
    CHECK(sets[k]["order"] == order[k]);
  }
}

TEST_CASE("cli: eval's and build's evaluation options are the table's, flag and help", "[cli]") {
  using namespace bvhlab;
  for (const auto& [command, reader] : {std::pair{"eval", EvalReader::Eval}, std::pair{"build", EvalReader::Build}}) {
    const CmdResult h = run_cmd({command, "--help"});
    REQUIRE(h.code == 0);
    size_t taken = 0;
    for (const EvalOption& o : eval_options()) {
      const EvalForm& f = o.form(reader);
      if (f.name.empty()) continue;
      ++taken;
      INFO(command << " " << f.name);
      CHECK(h.out.find("  " + f.name + " ") != std::string::npos);
      CHECK(h.out.find(f.help.empty() ? o.help : f.help) != std::string::npos);
    }
    CHECK(taken == (reader == EvalReader::Eval ? 18u : 2u));  // all but Python's quiet; embree_native and layout
  }
}

}  // namespace test_cli_cases
