#include "experiments/runner.hpp"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <set>
#include <sstream>

#include "builders/builder.hpp"
#include "core/build_info.hpp"
#include "core/error.hpp"
#include "datasets/scenes.hpp"
#include "experiments/commands.hpp"
#include "experiments/summary.hpp"

extern char** environ;

namespace bvhlab {
namespace fs = std::filesystem;
namespace {

const std::vector<std::string> kRaySets = {"primary", "shadow", "diffuse", "ao", "random"};

// Writes a sweep value into a pipeline stage: "binned_sah" + bins=4 -> "binned_sah:bins=4".
std::string with_param(const std::string& pipeline, const std::string& key, const std::string& value,
                       const std::string& where) {
  std::vector<std::string> stages;
  {
    std::stringstream ss(pipeline);
    std::string s;
    while (std::getline(ss, s, '+')) stages.push_back(s);
  }
  std::string stage_name, k = key;
  size_t target = 0;
  if (const auto dot = key.find('.'); dot != std::string::npos) {
    stage_name = key.substr(0, dot);
    k = key.substr(dot + 1);
    target = stages.size();
    for (size_t i = 0; i < stages.size(); ++i)
      if (stages[i].substr(0, stages[i].find(':')) == stage_name) { target = i; break; }
    if (target == stages.size())
      throw InputError(where + ": sweep key '" + key + "' names stage '" + stage_name + "', which pipeline '" +
                       pipeline + "' does not have");
  }
  std::string& st = stages[target];
  // A key both fixed in the pipeline and swept is ambiguous: refuse it.
  const auto colon = st.find(':');
  if (colon != std::string::npos) {
    std::stringstream ps(st.substr(colon + 1));
    std::string item;
    while (std::getline(ps, item, ','))
      if (item.substr(0, item.find('=')) == k)
        throw InputError(where + ": sweep key '" + key + "' is also fixed in pipeline '" + pipeline + "'");
  }
  st += (colon == std::string::npos ? ":" : ",") + k + "=" + value;
  std::string out;
  for (size_t i = 0; i < stages.size(); ++i) out += (i ? "+" : "") + stages[i];
  return out;
}

std::string sweep_value(const Json& v, const std::string& where) {
  if (v.is_number_integer()) return std::to_string(v.get<long long>());
  if (v.is_number_float()) {
    std::ostringstream os;
    os << std::setprecision(9) << v.get<double>();
    return os.str();
  }
  if (v.is_string()) return v.get<std::string>();
  throw InputError(where + ": sweep values must be numbers or strings, got " + v.dump());
}

template <class T>
std::vector<T> list_of(const Json& j, const std::string& where, const char* what) {
  std::vector<T> v;
  const Json arr = j.is_array() ? j : Json::array({j});
  if (arr.empty()) throw InputError(where + ": expected a non-empty list of " + what);
  for (const Json& e : arr) {
    try {
      v.push_back(e.get<T>());
    } catch (const Json::exception&) {
      throw InputError(where + ": expected " + what + ", got " + e.dump());
    }
  }
  return v;
}

void check_keys(const Json& obj, const std::set<std::string>& valid, const std::string& where) {
  for (auto it = obj.begin(); it != obj.end(); ++it)
    if (!valid.count(it.key())) {
      std::string list;
      for (const auto& k : valid) list += (list.empty() ? "" : ", ") + k;
      throw InputError(where + ": unknown key '" + it.key() + "'; valid keys: " + list);
    }
}

bool isatty_stderr() { return ::isatty(2) == 1; }

std::string fmt_seconds(double s) {
  std::ostringstream os;
  if (s < 60) os << int(s) << "s";
  else if (s < 3600) os << int(s / 60) << "m" << std::setw(2) << std::setfill('0') << int(s) % 60 << "s";
  else os << int(s / 3600) << "h" << std::setw(2) << std::setfill('0') << int(s / 60) % 60 << "m";
  return os.str();
}

}  // namespace

Json RunConfig::key() const {
  return Json{{"scene", scene}, {"pipeline", pipeline}, {"threads", threads}, {"runs", runs},
              {"rays", rays},   {"width", width},       {"epo", epo},         {"embree_native", embree_native},
              {"refit_to", refit_to}};
}

std::string RunConfig::id() const { return hash_hex(fnv1a64(key().dump())); }

void parse_shard(const std::string& text, unsigned& shard, unsigned& shards) {
  unsigned i = 0, n = 0;
  char slash = 0, extra = 0;
  std::istringstream is(text);
  if (!(is >> i >> slash >> n) || slash != '/' || (is >> extra) || n == 0 || i == 0 || i > n)
    throw InputError("--shard " + text + ": expected I/N with 1 <= I <= N");
  shard = i;
  shards = n;
}

Experiment load_experiment(const std::string& path, const std::vector<std::string>& scenes_override) {
  const Json j = read_json_file(path);
  if (!j.is_object()) throw InputError(path + ": an experiment is a JSON object");
  check_keys(j, {"name", "description", "scenes", "pipelines", "threads", "rays", "runs", "primary_width", "epo",
                 "embree_native", "animation"},
             path);
  Experiment e;
  e.path = path;
  e.name = j.value("name", fs::path(path).stem().string());
  if (!j.contains("scenes") && !j.contains("animation") && scenes_override.empty())
    throw InputError(path + ": 'scenes' is missing");
  if (!j.contains("pipelines")) throw InputError(path + ": 'pipelines' is missing");

  RunConfig base;
  base.runs = j.contains("runs") ? list_of<unsigned>(j["runs"], path + ": runs", "a positive integer").at(0) : 3;
  if (base.runs < 1 || base.runs > 1000) throw InputError(path + ": runs: expected 1..1000");
  if (j.contains("rays")) {
    base.rays = list_of<std::string>(j["rays"], path + ": rays", "ray set names");
    for (const auto& r : base.rays)
      if (std::find(kRaySets.begin(), kRaySets.end(), r) == kRaySets.end())
        throw InputError(path + ": rays: unknown ray set '" + r + "'; valid: primary, shadow, diffuse, ao, random");
  }
  base.width = j.contains("primary_width") ? j["primary_width"].get<unsigned>() : 256;
  if (base.width < 1 || base.width > 8192) throw InputError(path + ": primary_width: expected 1..8192");
  base.epo = j.value("epo", false);
  base.embree_native = j.value("embree_native", false);
  std::vector<unsigned> threads = {0};
  if (j.contains("threads")) threads = list_of<unsigned>(j["threads"], path + ": threads", "thread counts (0 = all cores)");

  // Pipelines: strings, or {"pipeline": "...", "sweep": {"key": [values]}}.
  std::vector<std::string> pipelines;
  const Json& pl = j["pipelines"];
  if (!pl.is_array() || pl.empty()) throw InputError(path + ": pipelines: expected a non-empty list");
  for (size_t p = 0; p < pl.size(); ++p) {
    const std::string where = path + ": pipelines[" + std::to_string(p) + "]";
    std::vector<std::string> expanded;
    if (pl[p].is_string()) {
      expanded.push_back(pl[p].get<std::string>());
    } else if (pl[p].is_object()) {
      check_keys(pl[p], {"pipeline", "sweep"}, where);
      if (!pl[p].contains("pipeline") || !pl[p]["pipeline"].is_string())
        throw InputError(where + ": 'pipeline' (a string) is missing");
      expanded.push_back(pl[p]["pipeline"].get<std::string>());
      if (pl[p].contains("sweep")) {
        const Json& sw = pl[p]["sweep"];
        if (!sw.is_object() || sw.empty()) throw InputError(where + ".sweep: expected an object of key: [values]");
        for (auto it = sw.begin(); it != sw.end(); ++it) {
          const std::string w = where + ".sweep." + it.key();
          if (!it.value().is_array() || it.value().empty()) throw InputError(w + ": expected a non-empty list of values");
          std::vector<std::string> next;
          for (const std::string& base_p : expanded)
            for (const Json& v : it.value()) {
              next.push_back(with_param(base_p, it.key(), sweep_value(v, w), w));
              try {
                Pipeline::parse(next.back());  // name the sweep key that brought a bad value
              } catch (const InputError& err) {
                throw InputError(w + ": " + err.what());
              }
            }
          expanded = std::move(next);
        }
      }
    } else {
      throw InputError(where + ": expected a pipeline string or {\"pipeline\": ..., \"sweep\": {...}}");
    }
    for (const auto& s : expanded) {
      try {
        Pipeline::parse(s);  // every key and range checked before anything runs
      } catch (const InputError& err) {
        throw InputError(where + ": " + err.what());
      }
      pipelines.push_back(s);
    }
  }

  std::vector<std::pair<std::string, std::string>> scene_frames;  // (scene, refit_to)
  if (!scenes_override.empty())
    for (const auto& s : scenes_override) scene_frames.push_back({s, ""});
  else if (j.contains("scenes"))
    for (const auto& s : list_of<std::string>(j["scenes"], path + ": scenes", "scene arguments")) scene_frames.push_back({s, ""});
  if (j.contains("animation")) {
    const Json& a = j["animation"];
    const std::string where = path + ": animation";
    check_keys(a, {"scene", "deform", "frames", "amplitude"}, where);
    if (!a.contains("scene") || !a["scene"].is_string()) throw InputError(where + ": 'scene' (a string) is missing");
    const std::string deform = a.value("deform", "twist");
    if (deform != "twist" && deform != "wave") throw InputError(where + ".deform: expected twist or wave");
    const unsigned frames = a.value("frames", 8u);
    if (frames < 1 || frames > 1000) throw InputError(where + ".frames: expected 1..1000");
    const double amp = a.value("amplitude", 1.0);
    for (unsigned f = 0; f <= frames; ++f) {
      std::ostringstream frame;
      frame << a["scene"].get<std::string>() << "@" << deform << "=" << std::setprecision(6) << amp * f / frames;
      scene_frames.push_back({a["scene"].get<std::string>(), frame.str()});
    }
  }

  for (const auto& [scene, frame] : scene_frames)
    for (const auto& p : pipelines)
      for (unsigned t : threads) {
        const bool refit = Pipeline::parse(p).has_pass("refit");
        // Animation frames: refit pipelines move the frame-0 tree to each frame, the
        // others are rebuilt on the frame itself (the baseline the refit is judged by).
        if (!frame.empty() && !refit) {
          RunConfig c = base;
          c.scene = frame;
          c.pipeline = p;
          c.threads = t;
          c.index = e.runs.size();
          e.runs.push_back(c);
          continue;
        }
        if (refit && frame.empty()) continue;  // refit only makes sense over frames
        RunConfig c = base;
        c.scene = scene;
        c.refit_to = frame;
        c.pipeline = p;
        c.threads = t;
        c.index = e.runs.size();
        e.runs.push_back(c);
      }
  if (e.runs.empty()) throw InputError(path + ": the experiment expands to no runs");
  return e;
}

namespace {

void write_results(const std::string& dir, const std::string& name, const std::string& shard, Json results) {
  Json out{{"schema", kResultsSchema}, {"experiment", name}, {"shard", shard}, {"results", std::move(results)}};
  write_json((fs::path(dir) / "results.json").string(), out);
}

}  // namespace

int cmd_run(const std::string& experiment_path, const RunnerOptions& o) {
  const Experiment e = load_experiment(experiment_path, o.scenes);
  std::error_code ec;
  fs::create_directories(fs::path(o.out_dir) / "runs", ec);
  if (ec) throw InputError(o.out_dir + ": cannot create output directory (" + ec.message() + ")");

  std::vector<const RunConfig*> mine;
  for (const RunConfig& c : e.runs)
    if (c.index % o.shards == o.shard - 1) mine.push_back(&c);

  const bool progress = !o.quiet && isatty_stderr();
  const auto start = std::chrono::steady_clock::now();
  size_t measured = 0, failed = 0;
  double measured_s = 0;
  Json results = Json::array();
  std::string loaded_name;
  Scene loaded;
  std::map<std::string, Json> native_builds;  // scene|threads|runs -> embree_native block
  for (size_t i = 0; i < mine.size(); ++i) {
    const RunConfig& c = *mine[i];
    const std::string file = (fs::path(o.out_dir) / "runs" / (c.id() + ".json")).string();
    if (fs::exists(file)) {
      try {
        Json prev = read_json_file(file);
        if (prev.value("tool_version", "") == build_info::kVersion && prev["key"] == c.key()) {
          results.push_back(prev["result"]);
          continue;
        }
      } catch (const InputError&) {
        // A run file cut short by a crash or a kill: measure again.
      }
    }
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (progress) {
      const size_t left = mine.size() - i;
      const std::string eta = measured ? fmt_seconds(measured_s / measured * left) : "?";
      std::cerr << "\r\033[K[" << i + 1 << "/" << mine.size() << "] " << c.scene << "  " << c.pipeline << "  threads "
                << (c.threads ? std::to_string(c.threads) : "all") << "  elapsed " << fmt_seconds(elapsed) << "  ETA "
                << eta << std::flush;
    }
    const auto t0 = std::chrono::steady_clock::now();
    Json r;
    try {
      if (loaded_name != c.scene) {
        loaded = load_scene(c.scene, true);
        loaded_name = c.scene;
      }
      Scene target;
      if (!c.refit_to.empty()) target = load_scene(c.refit_to, true);
      MeasureSpec m;
      m.pipeline = c.pipeline;
      m.threads = c.threads;
      m.runs = c.runs;
      m.eval = EvalSpec{c.rays, c.width, c.epo, c.embree_native, ""};
      // Embree's native builds depend on the scene, threads and runs alone: timed once
      // per run of the experiment, not once per pipeline.
      if (c.embree_native) {
        const Scene& target_scene = c.refit_to.empty() ? loaded : target;
        const std::string key = target_scene.name + "|" + std::to_string(c.threads) + "|" + std::to_string(c.runs);
        if (!native_builds.count(key)) native_builds[key] = embree_native_builds(target_scene, c.threads, c.runs);
        m.native_builds = &native_builds[key];
      }
      r = measure(m, loaded, c.refit_to.empty() ? nullptr : &target).result;
      if (!r.value("valid", false) || !r.value("valid_hits", true)) ++failed;
    } catch (const std::exception& err) {
      // One configuration failing (a scene that won't load, a builder that refuses)
      // must not lose the others; the failure is a result of its own.
      r = Json{{"schema", kResultSchema}, {"scene", {{"name", c.scene}}}, {"pipeline", c.pipeline},
               {"valid", false}, {"error", err.what()}};
      ++failed;
    }
    r["experiment"] = {{"name", e.name}, {"index", c.index}, {"id", c.id()}};
    if (!c.refit_to.empty()) r["experiment"]["refit_to"] = c.refit_to;
    write_json(file, Json{{"tool_version", build_info::kVersion}, {"key", c.key()}, {"result", r}});
    results.push_back(r);
    ++measured;
    measured_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  if (progress) std::cerr << "\r\033[K";
  write_results(o.out_dir, e.name, std::to_string(o.shard) + "/" + std::to_string(o.shards), results);
  if (!o.quiet) {
    print_summary(results, std::cout);
    std::cout << "\n" << results.size() << " results (" << measured << " measured now, " << results.size() - measured
              << " from earlier runs) in " << (fs::path(o.out_dir) / "results.json").string() << "\n";
  }
  if (failed) std::cerr << "bvhlab run: " << failed << " configuration(s) failed; see \"error\"/\"valid\" in the results\n";
  return failed ? 1 : 0;
}

int cmd_merge(const std::vector<std::string>& dirs, const std::string& out_dir) {
  std::map<size_t, Json> by_index;
  std::map<std::string, size_t> seen;
  std::string name;
  for (const auto& d : dirs) {
    const std::string path = (fs::path(d) / "results.json").string();
    const Json j = read_json_file(path);
    if (j.value("schema", "") != kResultsSchema) throw InputError(path + ": not a " + std::string(kResultsSchema) + " file");
    const std::string n = j.value("experiment", "");
    if (!name.empty() && n != name) throw InputError(path + ": experiment '" + n + "' differs from '" + name + "'");
    name = n;
    for (const Json& r : j["results"]) {
      if (!r.contains("experiment")) throw InputError(path + ": a result without its experiment index");
      const size_t idx = r["experiment"]["index"].get<size_t>();
      const std::string id = r["experiment"]["id"].get<std::string>();
      if (seen.count(id)) continue;  // the same configuration measured by two shards
      seen[id] = idx;
      by_index[idx] = r;
    }
  }
  Json results = Json::array();
  for (auto& [i, r] : by_index) results.push_back(std::move(r));
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) throw InputError(out_dir + ": cannot create output directory (" + ec.message() + ")");
  write_results(out_dir, name, "merged", results);
  std::cout << "merged " << results.size() << " results from " << dirs.size() << " directories into "
            << (fs::path(out_dir) / "results.json").string() << "\n";
  return 0;
}

int cmd_plot(const std::string& results_path, const std::string& out_dir) {
  if (!fs::exists(results_path)) throw InputError(results_path + ": no such file");
  std::string script = BVHLAB_SOURCE_DIR "/experiments/plot.py";
  if (const char* s = std::getenv("BVHLAB_PLOT_SCRIPT")) script = s;
  if (!fs::exists(script)) throw InputError(script + ": plot script not found (set BVHLAB_PLOT_SCRIPT)");
  std::string python = "/usr/bin/python3";
  if (const char* p = std::getenv("BVHLAB_PYTHON")) python = p;
  std::vector<std::string> args = {python, script, results_path, "--out", out_dir, "--machine", cpu_name()};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid;
  if (posix_spawn(&pid, python.c_str(), nullptr, nullptr, argv.data(), environ) != 0)
    throw InputError(python + ": cannot start (is python3-matplotlib installed? run scripts/setup.sh)");
  int status = 0;
  waitpid(pid, &status, 0);
  if (!WIFEXITED(status)) throw RunFailed("plot script was killed");
  const int rc = WEXITSTATUS(status);
  return rc;  // the script prints its own one-line error and exits 2 on bad input
}

}  // namespace bvhlab
