// The compiled half of the Python module bvhlab (docs/python.md): scenes, builds, trees
// and evaluations over the same library calls as the CLI; bvhlab/__init__.py wraps it.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <type_traits>
#include <variant>
#include <vector>

#include "builders/builder.hpp"
#include "layouts/layout.hpp"
#include "core/error.hpp"
#include "core/scene.hpp"
#include "core/tree.hpp"
#include "core/tree_io.hpp"
#include "datasets/scenes.hpp"
#include "measure/output_paths.hpp"
#include "measure/eval_options.hpp"
#include "measure/measure.hpp"
#include "measure/report.hpp"
#include "measure/results_csv.hpp"
#include "measure/summary.hpp"
#include "metrics/sah.hpp"
#include "traversal/ray_file.hpp"
#include "traversal/eval.hpp"
#include "traversal/exact.hpp"
#include "traversal/rays.hpp"
#include "traversal/traverse_wide.hpp"

namespace py = pybind11;

namespace bvhlab {
namespace {

using ScenePtr = std::shared_ptr<const Scene>;

// pybind11 passes None as an empty holder.
const Scene& need(const ScenePtr& s, const char* what) {
  if (!s) throw InputError(std::string(what) + ": expected a bvhlab.Scene, got None");
  return *s;
}

// A tree with what it belongs to. The scene is shared, so a tree keeps its scene alive
// however the Python objects are dropped; the node and reference arrays handed out
// are views whose base is the PyTree, so they keep it alive in turn.
struct PyTree {
  TreeFile file;              // the tree, and the scene count and hash it was built for
  ScenePtr scene;
  std::string pipeline;       // the result's "pipeline": the pipeline text, or file:PATH
  Json tree_name;             // config.tree of an evaluation: the file read, or null
  uint32_t max_leaf_size = 0;  // 0: unknown (a tree read from a file)
  float ct = 1.f, ci = 1.f;
  std::string layout = "bvh2";
  Json result;                // build's result JSON; null for a tree read from a file
};

// A tree's wide layout (Tree.wide): the wide tree an evaluation of that layout
// traverses, with the result's `layout` block for it.
struct PyWide {
  AnyWideTree tree;
  Layout layout;
  Json stats;
  ScenePtr scene;
  int width() const { return std::visit([](const auto& w) { return std::decay_t<decltype(w)>::kWidth; }, tree); }
};

py::object to_python(const Json& j) { return py::module_::import("json").attr("loads")(j.dump()); }

// numpy's view of Node (core/tree.hpp, docs/tree-format.md): 32 bytes each.
py::dtype node_dtype() {
  py::dict d;
  d["names"] = py::make_tuple("min", "max", "first", "count");
  d["formats"] = py::make_tuple(py::make_tuple("<f4", 3), py::make_tuple("<f4", 3), "<u4", "<u4");
  d["offsets"] = py::make_tuple(offsetof(Node, bounds) + offsetof(Aabb, min), offsetof(Node, bounds) + offsetof(Aabb, max),
                                offsetof(Node, first), offsetof(Node, count));
  d["itemsize"] = sizeof(Node);
  return py::dtype::from_args(d);
}

// A numeric argument as the text the CLI would read for it, refused with a one-line
// TypeError when it is no number (`integral`: no int). Taken as a Python object, not as
// a C++ unsigned or float: pybind11 would refuse -1 or 10**30 with a TypeError dumping
// the signature, and take NaN or a negative ct. An integral value as its digits (ct=-1
// reads "-1", as the CLI's --ct -1 does).
std::string number_text(const py::handle& v, const std::string& name, bool integral) {
  const bool number = !PyBool_Check(v.ptr()) && !PyUnicode_Check(v.ptr()) && !PyBytes_Check(v.ptr()) &&
                      (PyIndex_Check(v.ptr()) || (!integral && PyObject_HasAttrString(v.ptr(), "__float__")));
  if (!number)
    throw py::type_error(name + ": expected " + (integral ? "an int" : "a number") + ", got " +
                         py::str(py::type::handle_of(v).attr("__name__")).cast<std::string>());
  if (PyIndex_Check(v.ptr())) {
    const auto i = py::reinterpret_steal<py::object>(PyNumber_Index(v.ptr()));
    if (!i) throw py::error_already_set();
    return py::str(i);
  }
  return py::repr(py::float_(py::reinterpret_borrow<py::object>(v)));
}

// A numeric argument checked as the CLI checks the same option, with the same range and
// CLI11's message (measure/eval_options.hpp). The value is read from the text the range
// check read, so it is the value the CLI gets for the same digits.
template <class T>
T checked(const py::handle& v, const char* name, const OptionRange<T>& r) {
  const std::string text = number_text(v, name, std::is_integral_v<T>);
  if (const std::string e = range_error(r, text); !e.empty()) throw InputError(std::string(name) + ": " + e);
  T out{};
  CLI::detail::lexical_cast(text, out);
  return out;
}

template <class T>
std::optional<T> checked_or_none(const py::object& v, const char* name, const OptionRange<T>& r) {
  if (v.is_none()) return std::nullopt;
  return checked(v, name, r);
}

void read_only(py::array& a) { a.attr("setflags")(py::arg("write") = false); }

// A view of memory owned by `base`: read-only, as a tree or a scene never changes once
// made (a traversal trusts the indices check_tree and read_tree verified).
py::array view(py::dtype dt, std::vector<py::ssize_t> shape, std::vector<py::ssize_t> strides, const void* ptr,
               py::handle base) {
  py::array a(std::move(dt), std::move(shape), std::move(strides), ptr, base);
  read_only(a);
  return a;
}

template <class T>
void read_vertices(const py::array& a, std::vector<Vec3>& out) {
  auto v = a.unchecked<T, 2>();
  out.resize(size_t(v.shape(0)));
  for (py::ssize_t i = 0; i < v.shape(0); ++i) out[size_t(i)] = Vec3{float(v(i, 0)), float(v(i, 1)), float(v(i, 2))};
}

template <class T>
void read_triangles(const py::array& a, const std::vector<Vec3>& verts, std::vector<Triangle>& out) {
  auto t = a.unchecked<T, 2>();
  out.resize(size_t(t.shape(0)));
  for (py::ssize_t i = 0; i < t.shape(0); ++i) {
    size_t idx[3];
    for (int k = 0; k < 3; ++k) {
      const T x = t(i, k);
      // Compared in T's own signedness: a uint64 index past 2^63 is not a negative one.
      if ((std::is_signed_v<T> && x < 0) || uint64_t(x) >= verts.size())
        throw InputError("triangles[" + std::to_string(i) + ", " + std::to_string(k) + "] = " + std::to_string(x) +
                         ": not a vertex index (0.." + std::to_string(verts.size()) + "-1)");
      idx[k] = size_t(x);
    }
    out[size_t(i)] = Triangle{verts[idx[0]], verts[idx[1]], verts[idx[2]]};
  }
}

void expect_rows_by_3(const py::array& a, const char* what, const char* rows) {
  if (a.ndim() != 2 || a.shape(1) != 3)
    throw InputError(std::string(what) + ": expected an " + rows + " x 3 array, got shape " +
                     py::str(py::object(a.attr("shape"))).cast<std::string>());
}

// A big-endian array (numpy's '>f8', from a file written elsewhere) holds the same
// numbers; read it as its native-order copy rather than refuse its dtype.
py::array native_order(const py::array& a) {
  if (a.dtype().attr("isnative").cast<bool>()) return a;
  return a.attr("astype")(a.dtype().attr("newbyteorder")("="));
}

ScenePtr scene_from_arrays(const py::object& vertices_in, const py::object& triangles_in, const std::string& name) {
  py::array vertices = py::array::ensure(vertices_in), triangles = py::array::ensure(triangles_in);
  // A ragged list (rows of different lengths) is what numpy will not convert.
  for (const auto& [a, what] : {std::pair{&vertices, "vertices"}, std::pair{&triangles, "triangles"}})
    if (!*a) throw InputError(std::string(what) + ": not convertible to a numpy array (rows of unequal length?)");
  expect_rows_by_3(vertices, "vertices", "N");
  expect_rows_by_3(triangles, "triangles", "M");
  vertices = native_order(vertices);
  triangles = native_order(triangles);
  // Integer coordinates (a Python list of ints arrives as int64) are numbers like any
  // other: read through float64 rather than refused.
  if (const char k = vertices.dtype().kind(); k == 'i' || k == 'u') vertices = vertices.attr("astype")("float64");
  std::vector<Vec3> verts;
  const py::dtype vd = vertices.dtype(), td = triangles.dtype();
  if (vd.equal(py::dtype::of<float>())) read_vertices<float>(vertices, verts);
  else if (vd.equal(py::dtype::of<double>())) read_vertices<double>(vertices, verts);
  else throw InputError("vertices: dtype " + py::str(py::object(vd)).cast<std::string>() + ", expected float32, float64 or an integer type");
  if (triangles.shape(0) >= py::ssize_t(std::numeric_limits<uint32_t>::max()))
    throw InputError("triangles: " + std::to_string(triangles.shape(0)) + " rows; a scene holds fewer than 2^32");
  auto s = std::make_shared<Scene>();
  s->name = name;
  if (td.equal(py::dtype::of<int32_t>())) read_triangles<int32_t>(triangles, verts, s->triangles);
  else if (td.equal(py::dtype::of<int64_t>())) read_triangles<int64_t>(triangles, verts, s->triangles);
  else if (td.equal(py::dtype::of<uint32_t>())) read_triangles<uint32_t>(triangles, verts, s->triangles);
  else if (td.equal(py::dtype::of<uint64_t>())) read_triangles<uint64_t>(triangles, verts, s->triangles);
  else
    throw InputError("triangles: dtype " + py::str(py::object(td)).cast<std::string>() +
                     ", expected int32, int64, uint32 or uint64");
  s->classify();
  return s;
}

PyTree make_tree(Tree tree, ScenePtr scene) {
  PyTree t;
  t.file.triangle_count = scene->triangle_count();
  t.file.scene_hash = scene_hash(*scene);
  t.file.tree = std::move(tree);
  t.scene = std::move(scene);
  return t;
}

PyTree build(ScenePtr scene, const std::string& pipeline_text, const py::object& threads_in,
             const std::optional<std::string>& layout, ScenePtr refit_to) {
  need(scene, "scene");
  const unsigned threads = checked(threads_in, "threads", kThreadsRange);
  MeasureSpec spec;
  spec.pipeline = pipeline_text;
  spec.pipeline_option = "pipeline";
  spec.refit_option = "refit_to";
  spec.threads = threads;
  spec.eval.layout = layout.value_or("bvh2");
  Layout::parse(spec.eval.layout);
  Measured m;
  {
    py::gil_scoped_release nogil;
    m = measure(spec, *scene, refit_to.get());
  }
  PyTree t = make_tree(std::move(m.tree), refit_to ? refit_to : scene);
  t.pipeline = pipeline_text;
  t.tree_name = nullptr;
  t.max_leaf_size = m.common.max_leaf_size;
  t.ct = m.common.ct;
  t.ci = m.common.ci;
  t.layout = spec.eval.layout;
  t.result = std::move(m.result);
  return t;
}

PyWide wide_of(const PyTree& t, const std::optional<std::string>& layout, const py::object& threads_in) {
  const unsigned threads = checked(threads_in, "threads", kThreadsRange);
  PyWide w;
  w.layout = Layout::parse(layout.value_or(t.layout));  // bvh2 is refused by wide_layout_tree
  w.scene = t.scene;
  {
    py::gil_scoped_release nogil;
    Executor exec(threads);
    const auto t0 = std::chrono::steady_clock::now();
    w.tree = wide_layout_tree(*t.scene, t.file.tree, w.layout, exec);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    w.stats = wide_layout_json(w.layout, w.tree, t.ct, t.ci, ms);
  }
  return w;
}

// numpy's view of WideNode<W> (core/wide_tree.hpp): lo/hi[axis][slot], child[slot], count[slot].
template <int W>
py::dtype wide_node_dtype() {
  using N = WideNode<W>;
  py::dict d;
  d["names"] = py::make_tuple("lo", "hi", "child", "count");
  d["formats"] = py::make_tuple(py::make_tuple("<f4", py::make_tuple(3, W)), py::make_tuple("<f4", py::make_tuple(3, W)),
                                py::make_tuple("<u4", W), py::make_tuple("<u4", W));
  d["offsets"] = py::make_tuple(offsetof(N, lo), offsetof(N, hi), offsetof(N, child), offsetof(N, count));
  d["itemsize"] = sizeof(N);
  return py::dtype::from_args(d);
}

PyTree read_tree_file(const std::string& path, ScenePtr scene) {
  need(scene, "scene");
  TreeFile f;
  {
    py::gil_scoped_release nogil;
    f = read_tree(path);
    expect_tree_matches(f, *scene, path);
  }
  PyTree t;
  t.file = std::move(f);
  t.scene = std::move(scene);
  t.pipeline = "file:" + path;
  t.tree_name = path;
  return t;
}

struct CountsOwner {
  std::vector<RayCounters> counters;
};

// An evaluation option's value as bvhlab/__init__.py hands it over, its type checked
// there already (a bool for a flag, a str for text and paths, a str or a list of str
// for names), a number checked here.
EvalValue eval_value(const EvalOption& o, const py::handle& v) {
  switch (o.type) {
    case EvalType::Flag: return v.cast<bool>();
    case EvalType::Count: return number_text(v, o.python.name, true);
    case EvalType::Number: return number_text(v, o.python.name, false);
    case EvalType::Names:
      if (py::isinstance<py::str>(v)) return v.cast<std::string>();
      return v.cast<std::vector<std::string>>();
    case EvalType::Text:
    case EvalType::Path: return v.cast<std::string>();
  }
  throw InternalError("eval_value: option " + o.key + " of no type");
}

const char* type_text(EvalType t) {
  switch (t) {
    case EvalType::Names: return "names";
    case EvalType::Count: return "count";
    case EvalType::Number: return "number";
    case EvalType::Flag: return "flag";
    case EvalType::Text: return "text";
    case EvalType::Path: return "path";
  }
  return "?";
}

// The table of evaluation options as bvhlab/__init__.py builds evaluate()'s signature,
// checks and docstring from: per keyword argument, in order, its name, type, default
// (None where None is taken: the tree's own, or nothing), help, range, the item of a
// list, and the bvhlab eval flag it stands for.
py::list eval_options_list() {
  const EvalRequest d = eval_defaults(EvalReader::Python);
  py::list out;
  for (const EvalOption& o : eval_options()) {
    const EvalForm& f = o.python;
    if (f.name.empty()) continue;
    py::dict e;
    e["name"] = f.name;
    e["type"] = type_text(o.type);
    e["none"] = f.none;
    const EvalValue v = o.get(d);
    py::object def = py::none();
    if (!f.none) {
      if (o.type == EvalType::Names) def = py::tuple(py::cast(std::get<std::vector<std::string>>(v)));
      else if (o.type == EvalType::Flag) def = py::bool_(std::get<bool>(v));
      else if (o.type == EvalType::Count) def = py::int_(py::str(std::get<std::string>(v)));
      else if (o.type == EvalType::Number) def = py::float_(py::str(std::get<std::string>(v)));
      else def = py::str(std::get<std::string>(v));
    }
    e["default"] = def;
    e["help"] = f.help.empty() ? o.help : f.help;
    e["range"] = o.range;
    e["item"] = o.item;
    e["cli"] = o.eval.name.empty() ? py::object(py::none()) : py::object(py::str(o.eval.name));
    out.append(e);
  }
  return out;
}

// evaluate()'s two halves for bvhlab/__init__.py: the result dict, and per ray set its
// node_tests / tri_tests / node_visits / leaf_visits (and grid_only_entries on quantized layouts) as strided views over one kept counter array.
// `options`: every keyword argument but scene and tree, by name (eval_options_list).
// evaluate(rays=ARRAY): an N x 8 array of rays (origin xyz, tmin, direction xyz, tmax),
// any float dtype, as the set "file" of a ray file (traversal/ray_file.hpp).
std::shared_ptr<const RaySet> rays_of_array(const py::object& in, Query q) {
  py::array a = py::array::ensure(in);
  if (!a) throw InputError("rays: not convertible to a numpy array (rows of unequal length?)");
  if (a.ndim() != 2 || a.shape(1) != 8)
    throw InputError("rays: expected an N x 8 array (origin xyz, tmin, direction xyz, tmax), got shape " +
                     py::str(py::object(a.attr("shape"))).cast<std::string>());
  if (const char k = a.dtype().kind(); k != 'f' && k != 'i' && k != 'u')
    throw InputError("rays: dtype " + py::str(py::object(a.dtype())).cast<std::string>() + ", expected floats");
  const auto f = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(a);
  auto set = std::make_shared<RaySet>();
  set->name = kFileRaySet;
  set->query = q;
  set->rays = rays_from_rows(std::span<const float>(f.data(), size_t(f.size())), "rays");
  return set;
}

py::tuple evaluate_tree(ScenePtr scene, const PyTree& tree, const py::dict& options, const py::object& rays_array) {
  need(scene, "scene");
  EvalRequest r = eval_defaults(EvalReader::Python);
  // What None leaves: the tree's own layout and SAH costs.
  r.spec.layout = tree.layout;
  r.ct = tree.ct;
  r.ci = tree.ci;
  for (const auto& [k, v] : options) {
    const std::string name = py::str(k);
    const EvalOption* o = nullptr;
    for (const EvalOption& c : eval_options())
      if (c.python.name == name) o = &c;
    if (!o) throw py::type_error("evaluate() got an unexpected keyword argument '" + name + "'");
    if (v.is_none() && o->python.none) continue;
    set_eval_option(r, *o, eval_value(*o, v), EvalReader::Python);
  }
  if (!rays_array.is_none())
    r.spec.file_rays = rays_of_array(rays_array, r.spec.ray_query == "any" ? Query::AnyHit : Query::ClosestHit);
  check_eval_request(r, EvalReader::Python);
  EvalSpec& spec = r.spec;
  const std::string what = tree.tree_name.is_string() ? tree.tree_name.get<std::string>() : "tree (" + tree.pipeline + ")";
  if (!spec.heatmap.dir.empty()) name_heatmaps(spec.heatmap, tree.tree_name.is_string() ? what : "", tree.pipeline);
  expect_tree_matches(tree.file, *scene, what);
  EvalResult kept;
  EvalRun run;
  {
    py::gil_scoped_release nogil;
    run = eval_tree(*scene, tree.file.tree, tree.pipeline, tree.tree_name, spec, r.threads, r.ct, r.ci, &kept);
  }
  run.throw_if_invalid(what);
  run.throw_if_hits_disagree(scene->name);
  py::dict counts, hits;
  for (RaySetEval& s : kept.rays) {
    auto* owner = new CountsOwner{std::move(s.counters)};
    py::capsule base(owner, [](void* p) { delete static_cast<CountsOwner*>(p); });
    const auto n = py::ssize_t(owner->counters.size());
    const py::ssize_t stride = sizeof(RayCounters);
    const char* p = reinterpret_cast<const char*>(owner->counters.data());
    py::dict set;
    set["node_tests"] = view(py::dtype::of<uint32_t>(), {n}, {stride}, p + offsetof(RayCounters, node_tests), base);
    set["tri_tests"] = view(py::dtype::of<uint32_t>(), {n}, {stride}, p + offsetof(RayCounters, tri_tests), base);
    set["node_visits"] = view(py::dtype::of<uint32_t>(), {n}, {stride}, p + offsetof(RayCounters, node_visits), base);
    set["leaf_visits"] = view(py::dtype::of<uint32_t>(), {n}, {stride}, p + offsetof(RayCounters, leaf_visits), base);
    if (s.grid_only_entries)
      set["grid_only_entries"] =
          view(py::dtype::of<uint32_t>(), {n}, {stride}, p + offsetof(RayCounters, grid_only_entries), base);
    counts[py::str(s.name)] = set;
    // The answers as the bytes of --hits-out's records, which Python views as a
    // structured array (bvhlab/__init__.py: HIT_DTYPE).
    hits[py::str(s.name)] = py::bytes(reinterpret_cast<const char*>(s.answers.data()), s.answers.size() * sizeof(Hit));
  }
  return py::make_tuple(to_python(run.result), counts, hits);
}

std::string results_csv_text(const std::string& path) {
  std::error_code ec;
  const bool dir = std::filesystem::is_directory(path, ec);
  return results_csv(results_of_file(dir ? (std::filesystem::path(path) / "results.json").string() : path));
}

}  // namespace
}  // namespace bvhlab

PYBIND11_MODULE(_bvhlab, m) {
  using namespace bvhlab;
  m.doc() = "bvhlab's compiled core; import bvhlab instead (docs/python.md)";

  // The CLI's exit 2 (bad input) is ValueError, its exit 1 (a failed run, a broken
  // invariant) RuntimeError; the message is the line the CLI prints after "bvhlab: ...: ".
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const InputError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const RunFailed& e) {
      PyErr_SetString(PyExc_RuntimeError, e.what());
    } catch (const InternalError& e) {
      PyErr_SetString(PyExc_RuntimeError, e.what());
    } catch (const OutOfMemory& e) {
      PyErr_SetString(PyExc_MemoryError, e.what());
    }
  });

  py::class_<Scene, std::shared_ptr<Scene>>(m, "Scene")
      .def_property_readonly("name", [](const Scene& s) { return s.name; })
      .def_property_readonly("triangle_count", &Scene::triangle_count)
      .def_property_readonly("included_count", &Scene::included_count)
      .def_property_readonly("hash", [](const Scene& s) { return hash_hex(scene_hash(s)); })
      .def_property_readonly("excluded", [](const Scene& s) { return s.excluded; })
      .def_property_readonly("triangles",
                             [](py::object self) {
                               const Scene& s = self.cast<const Scene&>();
                               return view(py::dtype::of<float>(), {py::ssize_t(s.triangles.size()), 3, 3},
                                           {py::ssize_t(sizeof(Triangle)), py::ssize_t(sizeof(Vec3)), py::ssize_t(sizeof(float))},
                                           s.triangles.data(), self);
                             })
      .def("__len__", &Scene::triangle_count)
      .def("__repr__", [](const Scene& s) {
        return "<bvhlab.Scene " + s.name + ": " + std::to_string(s.triangle_count()) + " triangles>";
      });

  // Before Tree, whose wide() returns it: a signature names only classes already known.
  py::class_<PyWide>(m, "WideTree")
      .def_property_readonly("layout", [](const PyWide& w) { return w.layout.text(); })
      .def_property_readonly("width", &PyWide::width)
      .def_property_readonly("pack", [](const PyWide& w) { return std::visit([](const auto& t) { return t.pack; }, w.tree); })
      .def_property_readonly("scene", [](const PyWide& w) { return std::const_pointer_cast<Scene>(w.scene); })
      .def_property_readonly("stats", [](const PyWide& w) { return to_python(w.stats); })
      .def_property_readonly("nodes",
                             [](py::object self) {
                               const PyWide& w = self.cast<const PyWide&>();
                               return std::visit(
                                   [&](const auto& t) {
                                     constexpr int W = std::decay_t<decltype(t)>::kWidth;
                                     return view(wide_node_dtype<W>(), {py::ssize_t(t.nodes.size())},
                                                 {py::ssize_t(sizeof(WideNode<W>))}, t.nodes.data(), self);
                                   },
                                   w.tree);
                             })
      .def_property_readonly("refs",
                             [](py::object self) {
                               const PyWide& w = self.cast<const PyWide&>();
                               return std::visit(
                                   [&](const auto& t) {
                                     return view(py::dtype::of<uint32_t>(), {py::ssize_t(t.refs.size())},
                                                 {py::ssize_t(sizeof(uint32_t))}, t.refs.data(), self);
                                   },
                                   w.tree);
                             })
      .def("__repr__", [](const PyWide& w) {
        const size_t nodes = std::visit([](const auto& t) { return t.nodes.size(); }, w.tree);
        return "<bvhlab.WideTree " + w.layout.name + " on " + w.scene->name + ": " + std::to_string(nodes) + " nodes>";
      });
  m.attr("EMPTY_SLOT") = kEmptySlot;

  py::class_<PyTree>(m, "Tree")
      .def_property_readonly("scene", [](const PyTree& t) { return std::const_pointer_cast<Scene>(t.scene); })
      .def_property_readonly("pipeline", [](const PyTree& t) { return t.pipeline; })
      .def_property_readonly("layout", [](const PyTree& t) { return t.layout; })
      .def_property_readonly("spatial_splits", [](const PyTree& t) { return t.file.tree.spatial_splits; })
      .def_property_readonly("result", [](const PyTree& t) { return t.result.is_null() ? py::object(py::none()) : to_python(t.result); })
      .def_property_readonly("layout_stats", [](const PyTree& t) {
        return t.result.contains("layout") ? to_python(t.result["layout"]) : py::object(py::none());
      })
      .def_property_readonly("nodes",
                             [](py::object self) {
                               const PyTree& t = self.cast<const PyTree&>();
                               return view(node_dtype(), {py::ssize_t(t.file.tree.nodes.size())}, {py::ssize_t(sizeof(Node))},
                                           t.file.tree.nodes.data(), self);
                             })
      .def_property_readonly("refs",
                             [](py::object self) {
                               const PyTree& t = self.cast<const PyTree&>();
                               return view(py::dtype::of<uint32_t>(), {py::ssize_t(t.file.tree.refs.size())},
                                           {py::ssize_t(sizeof(uint32_t))}, t.file.tree.refs.data(), self);
                             })
      .def("sah",
           [](const PyTree& t, const py::object& ct, const py::object& ci) {
             return sah_cost(t.file.tree, checked_or_none(ct, "ct", kCtRange).value_or(t.ct),
                             checked_or_none(ci, "ci", kCiRange).value_or(t.ci))
                 .cost;
           },
           py::arg("ct") = py::none(), py::arg("ci") = py::none())
      .def("check",
           [](const PyTree& t) {
             py::gil_scoped_release nogil;
             return check_tree(t.file.tree, *t.scene, t.max_leaf_size);
           })
      .def("write",
           // A path, so that pathlib.Path works as str does (pybind11/stl/filesystem.h).
           [](const PyTree& t, const std::filesystem::path& path) {
             py::gil_scoped_release nogil;
             write_file_atomic(path.string(), encode_tree(t.file.tree, t.file.triangle_count, t.file.scene_hash));
           },
           py::arg("path"))
      // Tree.wide (bvhlab/__init__.py) checks the layout's type as the module's functions do.
      .def("_wide", &wide_of, py::arg("layout"), py::arg("threads"))
      .def("__repr__", [](const PyTree& t) {
        return "<bvhlab.Tree " + t.pipeline + " on " + t.scene->name + ": " + std::to_string(t.file.tree.nodes.size()) +
               " nodes, " + std::to_string(t.file.tree.refs.size()) + " refs>";
      });

  m.def("scene",
        [](const std::string& name, bool quiet) {
          py::gil_scoped_release nogil;
          return std::make_shared<Scene>(load_scene(name, quiet));
        },
        py::arg("name"), py::arg("quiet") = true);
  m.def("scene_from_arrays", &scene_from_arrays, py::arg("vertices"), py::arg("triangles"), py::arg("name") = "arrays");
  m.def("build",
        [](std::shared_ptr<Scene> scene, const std::string& pipeline, const py::object& threads,
           const std::optional<std::string>& layout, std::shared_ptr<Scene> refit_to) {
          return build(std::move(scene), pipeline, threads, layout, std::move(refit_to));
        },
        py::arg("scene"), py::arg("pipeline"), py::arg("threads") = 0, py::arg("layout") = py::none(),
        py::arg("refit_to") = py::none());
  m.def("read_tree",
        [](const std::string& path, std::shared_ptr<Scene> scene) { return read_tree_file(path, std::move(scene)); },
        py::arg("path"), py::arg("scene"));
  m.def("evaluate",
        [](std::shared_ptr<Scene> scene, const PyTree* tree, const py::dict& options, const py::object& rays) {
          if (!tree) throw InputError("tree: expected a bvhlab.Tree, got None");
          return evaluate_tree(std::move(scene), *tree, options, rays);
        },
        py::arg("scene"), py::arg("tree"), py::arg("options"), py::arg("rays") = py::none());
  m.def("eval_options", &eval_options_list);
  m.def("builders", [] { return to_python(builders_json()); });
  m.def("results_csv", &results_csv_text, py::arg("path"));
}
