// The table of evaluation options: see eval_options.hpp.
#include "measure/eval_options.hpp"

#include <filesystem>
#include <sstream>
#include <type_traits>

#include "core/strings.hpp"
#include "layouts/layout.hpp"
#include "core/error.hpp"
#include "measure/heatmap.hpp"
#include "measure/output_paths.hpp"
#include "measure/measure.hpp"
#include "traversal/embree_scene.hpp"
#include "traversal/exact.hpp"
#include "traversal/ray_file.hpp"
#include "traversal/rays.hpp"
#include "traversal/traverse_wide.hpp"

namespace bvhlab {
namespace {

template <class T>
using Field = T& (*)(EvalRequest&);

// A field of a request the option only reads (Field hands out the one reference).
template <class T>
const T& read(Field<T> field, const EvalRequest& r) {
  return field(const_cast<EvalRequest&>(r));
}

EvalOption base(std::string key, EvalType type, std::string help) {
  EvalOption o;
  o.key = key;
  o.type = type;
  o.help = std::move(help);
  // Python spells every option by its key; the other readers name theirs in the table.
  o.python.name = std::move(key);
  return o;
}

EvalOption names_option(std::string key, Field<std::vector<std::string>> field, std::vector<std::string> choices,
                        std::string item, std::string help) {
  EvalOption o = base(std::move(key), EvalType::Names, std::move(help));
  o.range = join(choices, ",");
  o.choices = std::move(choices);
  o.item = std::move(item);
  o.set = [field](EvalRequest& r, const EvalValue& v) {
    field(r) = std::holds_alternative<std::string>(v) ? split_list(std::get<std::string>(v))
                                                      : std::get<std::vector<std::string>>(v);
  };
  o.get = [field](const EvalRequest& r) { return EvalValue(read(field, r)); };
  return o;
}

// A Count (an unsigned T) or a Number (a float) in `range`, read from its text as CLI11
// reads it.
template <class T>
EvalOption ranged_option(std::string key, Field<T> field, OptionRange<T> range, std::string help) {
  constexpr bool integral = std::is_integral_v<T>;
  EvalOption o = base(std::move(key), integral ? EvalType::Count : EvalType::Number, std::move(help));
  std::ostringstream shown;
  shown << range.min << ".." << range.max;
  o.range = shown.str();
  if constexpr (integral) o.lo = static_cast<long long>(range.min), o.hi = static_cast<long long>(range.max);
  o.type_name = CLI::detail::type_name<T>();
  o.range_error = [range](const std::string& text) { return bvhlab::range_error(range, text); };
  o.check = range_check(range);
  o.set = [field](EvalRequest& r, const EvalValue& v) {
    T x{};
    CLI::detail::lexical_cast(std::get<std::string>(v), x);
    field(r) = x;
  };
  o.get = [field](const EvalRequest& r) {
    std::ostringstream os;
    os << read(field, r);
    return EvalValue(os.str());
  };
  return o;
}

EvalOption flag_option(std::string key, Field<bool> field, std::string help) {
  EvalOption o = base(std::move(key), EvalType::Flag, std::move(help));
  o.set = [field](EvalRequest& r, const EvalValue& v) { field(r) = std::get<bool>(v); };
  o.get = [field](const EvalRequest& r) { return EvalValue(read(field, r)); };
  return o;
}

EvalOption text_option(std::string key, EvalType type, Field<std::string> field, std::string help) {
  EvalOption o = base(std::move(key), type, std::move(help));
  o.set = [field](EvalRequest& r, const EvalValue& v) { field(r) = std::get<std::string>(v); };
  o.get = [field](const EvalRequest& r) { return EvalValue(read(field, r)); };
  return o;
}

std::vector<EvalOption> make_table() {
  std::vector<EvalOption> t;
  {
    EvalOption o = names_option(
        "rays", [](EvalRequest& r) -> auto& { return r.spec.rays; }, ray_set_names(), "ray set",
        "comma-separated ray sets: " + join(ray_set_names(), ","));
    o.eval_default = "primary,diffuse";
    o.eval.name = "--rays";
    o.experiment.name = "rays";
    o.python.help = "a list of ray sets, or comma-separated text: " + join(ray_set_names(), ",") +
                    "; or an N x 8 array of rays (origin xyz, tmin, direction xyz, tmax), traced alone as the set file";
    // Every reader's setting marks the sets as the user's (eval_defaults unmarks its own).
    o.set = [set = o.set](EvalRequest& r, const EvalValue& v) {
      set(r, v);
      r.rays_given = true;
    };
    t.push_back(std::move(o));
  }
  {
    EvalOption o = ranged_option<unsigned>(
        "threads", [](EvalRequest& r) -> auto& { return r.threads; }, kThreadsRange, threads_help("threads"));
    o.eval.name = "--threads";
    o.experiment.name = "threads";  // the builds' thread counts, which evaluate too
    o.experiment.axis = true;
    t.push_back(std::move(o));
  }
  {
    EvalOption o = ranged_option<unsigned>(
        "width", [](EvalRequest& r) -> auto& { return r.spec.width; }, kWidthRange, "primary rays per row (and column)");
    o.eval.name = "--width";
    o.experiment.name = "primary_width";
    t.push_back(std::move(o));
  }
  {
    EvalOption o = text_option(
        "camera", EvalType::Text, [](EvalRequest& r) -> auto& { return r.camera; },
        "primary camera: framed (the scene box fills the image; default), eye=X,Y,Z,target=X,Y,Z[,up=X,Y,Z][,fov=DEG] "
        "(placed, e.g. inside a room; up 0,1,0 and a vertical fov of 45 unless given), or legacy (the 45 deg view of results "
        "before it)");
    o.range = join(camera_names(), "|");
    o.eval.name = "--camera";
    t.push_back(std::move(o));
  }
  auto sah_cost = [&t](std::string key, Field<float> field, OptionRange<float> range, const std::string& what) {
    EvalOption o = ranged_option<float>(key, field, range, "SAH cost of " + what + " (default 1)");
    o.eval.name = "--" + key;
    o.python.none = true;
    o.python.help = "SAH cost of " + what + "; None: the pipeline's (1 for a tree read from a file)";
    t.push_back(std::move(o));
  };
  sah_cost("ct", [](EvalRequest& r) -> auto& { return r.ct; }, kCtRange, "an inner node");
  sah_cost("ci", [](EvalRequest& r) -> auto& { return r.ci; }, kCiRange, "a triangle test");
  {
    EvalOption o = flag_option("epo", [](EvalRequest& r) -> auto& { return r.spec.epo; },
                               "also compute EPO (slow on large scenes)");
    o.eval.name = "--epo";
    o.experiment.name = "epo";
    t.push_back(std::move(o));
  }
  {
    EvalOption o = flag_option("embree_native", [](EvalRequest& r) -> auto& { return r.spec.embree_native; },
                               "trace the same rays with Embree's own BVH (MEDIUM) beside ours: the embree_native "
                               "block");
    o.eval_default = "true";
    o.eval.name = "--no-embree";
    o.eval.help = "skip the embree_native baseline";
    o.eval.inverted = true;
    // Without rays, build times Embree's native scene builds; with them, they are traced too.
    o.build.name = "--embree-native";
    o.build.help = "also time Embree's own scene build (rtcCommitScene, MEDIUM and HIGH), as many runs: embree_native";
    o.experiment.name = "embree_native";
    t.push_back(std::move(o));
  }
  {
    EvalOption o = text_option(
        "embree_accel", EvalType::Text, [](EvalRequest& r) -> auto& { return r.spec.embree_accel; },
        "also time these of Embree's triangle accelerators (its device configuration tri_accel), comma-separated: "
        "bvh4.triangle4, bvh8.triangle4, qbvh8.triangle4i, ... (docs/evaluation.md); each gets its build time, "
        "memory and Mrays/s in embree_native.accels");
    o.eval.name = "--embree-accel";
    t.push_back(std::move(o));
  }
  {
    EvalOption o = text_option("debug_out", EvalType::Path, [](EvalRequest& r) -> auto& { return r.spec.debug_out; },
                               "write every disagreement with the reference here");
    o.eval.name = "--debug-out";
    t.push_back(std::move(o));
  }
  {
    EvalOption o = text_option("ray_file", EvalType::Text, [](EvalRequest& r) -> auto& { return r.spec.ray_file; },
                               "also trace the rays of this .npy file, float32 (N, 8): origin xyz, tmin, direction "
                               "xyz, tmax (docs/evaluation.md, \"Ray files\"); reported as rays.file. Without "
                               "--rays, only these");
    o.eval.name = "--ray-file";
    t.push_back(std::move(o));
  }
  {
    EvalOption o = text_option("ray_query", EvalType::Text, [](EvalRequest& r) -> auto& { return r.spec.ray_query; },
                               "closest (default) or any: what the ray file's rays ask");
    o.range = "closest|any";
    o.eval.name = "--ray-query";
    o.python.name = "query";
    o.python.help = "closest (default) or any: what the rays of an array given as rays= ask";
    t.push_back(std::move(o));
  }
  {
    EvalOption o = text_option("hits_out", EvalType::Path, [](EvalRequest& r) -> auto& { return r.spec.hits_out; },
                               "write each traced set's per-ray answers here (.npy records tri <u4, t, u, v <f4; "
                               "tri 4294967295: a miss); with several sets, STEM.<set>.npy each");
    o.eval.name = "--hits-out";
    t.push_back(std::move(o));
  }
  {
    EvalOption o = ranged_option<uint32_t>(
        "exact_rays", [](EvalRequest& r) -> auto& { return r.spec.exact_rays; }, kExactRaysRange,
        "rays per set checked against the exact (CGAL) closest hit, evenly strided; 0: none (default " +
            std::to_string(EvalSpec{}.exact_rays) + ")");
    o.eval.name = "--exact-rays";
    t.push_back(std::move(o));
  }
  {
    EvalOption o = ranged_option<uint32_t>(
        "trace_runs", [](EvalRequest& r) -> auto& { return r.spec.trace_runs; }, kTraceRunsRange,
        "timed trace runs per ray set, on 1 thread and on all, after a warm-up: their median is the rate, "
        "their slowest and fastest its spread (default " + std::to_string(EvalSpec{}.trace_runs) + ")");
    o.eval.name = "--trace-runs";
    o.experiment.name = "trace_runs";
    t.push_back(std::move(o));
  }
  {
    EvalOption o = text_option(
        "layout", EvalType::Text, [](EvalRequest& r) -> auto& { return r.spec.layout; },
        "what the rays traverse: bvh2 (the tree as stored; default), bvh4, bvh8[:collapse=sah|greedy,"
        "max_leaf_size=N,pack=4|1,ct=X,ci=Y], or Embree's own wide tree embree4, embree8[:quality=low|medium|high,"
        "max_leaf_size=N,ct=X,ci=Y] (docs/layouts.md)");
    o.eval.name = "--layout";
    o.build.name = "--layout";
    o.build.help = "also collapse the tree to a layout and report it: bvh2 (default), bvh4, bvh8[:collapse=sah|greedy,...]";
    o.experiment.name = "layouts";
    o.experiment.axis = true;
    o.python.none = true;
    o.python.help = "what the rays traverse: bvh2, bvh4, bvh8[:...], embree4, embree8[:...] (docs/layouts.md); "
                    "None: the tree's own (build(..., layout=...); bvh2 for a tree read from a file)";
    t.push_back(std::move(o));
  }
  {
    EvalOption o = text_option("kernel", EvalType::Text, [](EvalRequest& r) -> auto& { return r.spec.kernel; },
                               "traversal kernel: auto (default: the fastest this CPU runs), scalar, sse4, avx2, "
                               "avx512");
    o.eval.name = "--kernel";
    o.python.help = "traversal kernel: auto or \"\" (the fastest this CPU runs), scalar, sse4, avx2, avx512";
    t.push_back(std::move(o));
  }
  {
    EvalOption o = text_option(
        "heatmap_dir", EvalType::Path, [](EvalRequest& r) -> auto& { return r.spec.heatmap.dir; },
        "write the primary rays' per-pixel node tests, triangle tests and their sum here (.npy, .json, .png; "
        "adds primary to --rays)");
    o.eval.name = "--heatmap";
    // true: DIR/heatmaps, below the run's output directory (experiments/runner.cpp).
    o.experiment.name = "heatmaps";
    o.experiment.flag_value = "heatmaps";
    o.python.none = true;
    o.python.help = "write the primary rays' per-pixel node tests, triangle tests and their sum into this "
                    "directory (.npy, .json, .png; adds primary to rays); None: no heatmaps";
    t.push_back(std::move(o));
  }
  {
    // Python's alone: the CLI's --quiet is each command's own (no table on stdout), and
    // bvhlab eval and bvhlab run always warn of disagreeing rays.
    EvalOption o = flag_option("quiet", [](EvalRequest& r) -> auto& { return r.spec.quiet; },
                               "no warnings about rays that disagree with the reference on stderr (the result "
                               "still counts them)");
    t.push_back(std::move(o));
  }
  return t;
}

}  // namespace

std::string threads_help(const std::string& what) {
  return what + " (0 = default: all cores; at most " + std::to_string(kMaxThreads) + ")";
}

const EvalForm& EvalOption::form(EvalReader reader) const {
  switch (reader) {
    case EvalReader::Eval: return eval;
    case EvalReader::Build: return build;
    case EvalReader::Experiment: return experiment;
    case EvalReader::Python: return python;
  }
  throw InternalError("EvalOption::form: no such reader");
}

const std::vector<EvalOption>& eval_options() {
  static const std::vector<EvalOption> table = make_table();
  return table;
}

const EvalOption& eval_option(const std::string& key) {
  for (const EvalOption& o : eval_options())
    if (o.key == key) return o;
  throw InternalError("no evaluation option '" + key + "'");
}

const std::string& eval_option_name(const std::string& key, EvalReader reader) {
  return eval_option(key).form(reader).name;
}

EvalRequest eval_defaults(EvalReader reader) {
  EvalRequest r;
  if (reader == EvalReader::Python) {
    r.spec.debug_hint = "debug_out=PATH";
    r.spec.trace_runs_hint = "trace_runs=N";
  }
  if (reader == EvalReader::Experiment) {
    r.spec.debug_hint = "bvhlab build --tree T, then bvhlab eval --tree T --debug-out FILE";
    r.spec.trace_runs_hint = "\"trace_runs\": N in the experiment file";
  }
  if (reader != EvalReader::Eval && reader != EvalReader::Python) return r;
  // Each through set_eval_option, so that a default its own range refuses is caught.
  for (const EvalOption& o : eval_options()) {
    if (o.eval_default.empty()) continue;
    if (o.type == EvalType::Flag) set_eval_option(r, o, o.eval_default == "true", reader);
    else set_eval_option(r, o, o.eval_default, reader);
  }
  r.rays_given = false;  // the default's, not the user's
  return r;
}

void set_eval_option(EvalRequest& r, const EvalOption& o, const EvalValue& v, EvalReader reader) {
  const EvalForm& f = o.form(reader);
  if (std::holds_alternative<bool>(v) && !f.flag_value.empty()) {
    o.set(r, std::get<bool>(v) ? f.flag_value : std::string());
    return;
  }
  if (o.range_error)
    if (const std::string e = o.range_error(std::get<std::string>(v)); !e.empty())
      throw InputError((f.name.empty() ? o.key : f.name) + ": " + e);
  o.set(r, v);
}

bool check_eval_request(EvalRequest& r, EvalReader reader) {
  EvalSpec& s = r.spec;
  const std::string& heatmap = eval_option_name("heatmap_dir", reader);
  check_output_dir(s.heatmap.dir, heatmap);
  check_output_file(s.debug_out, eval_option_name("debug_out", reader), false);
  check_output_file(s.hits_out, eval_option_name("hits_out", reader), false);
  s.embree_accels.clear();
  if (!s.embree_accel.empty()) {
    const std::string& name = eval_option_name("embree_accel", reader);
    for (const std::string& a : split_list(s.embree_accel)) {
      if (a == "default") throw InputError(name + ": 'default' is timed always (embree_native); name others");
      try {
        embree_device_for(a);
      } catch (const InputError& e) {
        throw InputError(name + ": " + e.what());
      }
      if (std::find(s.embree_accels.begin(), s.embree_accels.end(), a) != s.embree_accels.end())
        throw InputError(name + ": '" + a + "' given twice");
      s.embree_accels.push_back(a);
    }
    if (!s.embree_native) throw InputError(name + ": needs Embree's baseline, which is off");
  }
  const std::string& query_name = eval_option_name("ray_query", reader);
  if (!s.ray_query.empty() && s.ray_query != "closest" && s.ray_query != "any")
    throw InputError(query_name + " " + s.ray_query + ": closest or any");
  if (!s.ray_file.empty()) {
    auto set = std::make_shared<RaySet>();
    set->name = kFileRaySet;
    set->query = s.ray_query == "any" ? Query::AnyHit : Query::ClosestHit;
    set->rays = read_ray_file(s.ray_file);
    s.file_rays = std::move(set);
  } else if (!s.ray_query.empty() && !s.file_rays) {
    throw InputError(query_name + ": applies to the rays of " +
                     (reader == EvalReader::Python ? std::string("an array given as rays=") : std::string("--ray-file")) +
                     ", which are not given");
  }
  if (s.file_rays && !r.rays_given) s.rays.clear();
  // The result then reports the primary rays too, so the heatmap's sums can be checked
  // against its means.
  const bool added = !s.heatmap.dir.empty() && add_primary_rays(s.rays);
  if (!s.heatmap.dir.empty()) s.heatmap.option = heatmap;
  if (is_camera_pose(r.camera)) {
    s.camera = CameraKind::Placed;
    s.camera_pose = parse_camera_pose(r.camera, eval_option_name("camera", reader));
  } else {
    try {
      s.camera = parse_camera(r.camera);
    } catch (const InputError& e) {
      throw InputError(eval_option_name("camera", reader) + ": " + e.what());
    }
  }
  const Layout layout = Layout::parse(s.layout);
  if (layout.config.width != 2) pick_kernel(int(layout.config.width), s.kernel);
  return added;
}

void name_heatmaps(HeatmapSpec& h, const std::string& tree_file, const std::string& pipeline) {
  h.label = tree_file.empty() ? pipeline : std::filesystem::path(tree_file).stem().string();
  h.tree = tree_file;
}

}  // namespace bvhlab
