// The scene argument (docs/scenes.md): splits off the `@name=value` modifiers,
// loads the base (file, cgal:, proc:) and applies the modifiers in the order given.
#include "datasets/scenes.hpp"

#include <charconv>
#include <cmath>
#include <iostream>

#include "core/error.hpp"
#include "datasets/detail.hpp"
#include "datasets/lod.hpp"

namespace bvhlab {
namespace {

struct Modifier {
  std::string name, value;
};

// A modifier is a trailing `@word=value` without '/' in it, so a path such as
// `scans@home/x.off` or `me@host.off` stays a path.
std::string split_modifiers(const std::string& arg, std::vector<Modifier>& mods) {
  std::string base = arg;
  for (;;) {
    const size_t at = base.rfind('@');
    if (at == std::string::npos) break;
    const std::string tail = base.substr(at + 1);
    const size_t eq = tail.find('=');
    if (eq == std::string::npos || eq == 0 || tail.find('/') != std::string::npos) break;
    bool word = true;
    for (size_t i = 0; i < eq; ++i) word = word && std::isalpha(static_cast<unsigned char>(tail[i]));
    if (!word) break;
    mods.insert(mods.begin(), {tail.substr(0, eq), tail.substr(eq + 1)});
    base.resize(at);
  }
  return base;
}

int parse_subdiv(const std::string& arg, const std::string& value) {
  int k = -1;
  auto [p, ec] = std::from_chars(value.data(), value.data() + value.size(), k);
  if (ec != std::errc() || p != value.data() + value.size() || value.empty() || k < 0 || k > 6)
    throw InputError(arg + ": @subdiv=" + value + " is not valid (K must be an integer in 0..6)");
  return k;
}

// @scale=S multiplies every coordinate by S, @translate=T adds T to each: for
// coordinate-range tests (1e18, 1e-30, far from the origin). @twist=A and @wave=A
// deform (datasets/deform.cpp) for animation frames.
double parse_finite(const std::string& arg, const Modifier& m) {
  double v = 0;
  auto [p, ec] = std::from_chars(m.value.data(), m.value.data() + m.value.size(), v);
  if (ec != std::errc() || p != m.value.data() + m.value.size() || m.value.empty() || !std::isfinite(v) ||
      !std::isfinite(float(v)) || (m.name == "scale" && v == 0))
    throw InputError(arg + ": @" + m.name + "=" + m.value + " is not valid (a finite float" +
                     (m.name == "scale" ? ", not 0)" : ")"));
  return v;
}

double parse_lod(const std::string& arg, const std::string& value) {
  double r = 0;
  auto [p, ec] = std::from_chars(value.data(), value.data() + value.size(), r);
  if (ec != std::errc() || p != value.data() + value.size() || value.empty() || !(r > 0 && r <= 1))
    throw InputError(arg + ": @lod=" + value + " is not valid (R must be a number in (0, 1])");
  return r;
}

// The modifiers of `arg`, each validated, in the order given; `base` gets the rest.
std::vector<std::pair<std::string, double>> parse_steps(const std::string& arg, std::string& base) {
  std::vector<Modifier> mods;
  base = split_modifiers(arg, mods);
  std::vector<std::pair<std::string, double>> steps;
  for (const Modifier& m : mods) {
    if (m.name == "subdiv") steps.push_back({m.name, parse_subdiv(arg, m.value)});
    else if (m.name == "lod") steps.push_back({m.name, parse_lod(arg, m.value)});
    else if (m.name == "scale" || m.name == "translate" || m.name == "twist" || m.name == "wave")
      steps.push_back({m.name, parse_finite(arg, m)});
    else
      throw InputError(arg + ": unknown modifier '@" + m.name +
                       "' (valid: @subdiv=K, @lod=R, @scale=S, @translate=T, @twist=A, @wave=A)");
  }
  return steps;
}

}  // namespace

void resolve_scene(const std::string& arg) {
  std::string base;
  parse_steps(arg, base);
  if (base.rfind("cgal:", 0) == 0) {
    detail::cgal_mesh_path(base.substr(5));
  } else if (base.rfind("proc:", 0) == 0) {
    detail::check_procedural(base.substr(5));
  } else {
    detail::check_mesh_path(base);
  }
}

Scene load_scene(const std::string& arg, bool quiet) {
  // Validated before any loading, so a typo fails fast; applied in the order given.
  std::string base;
  const auto steps = parse_steps(arg, base);

  Scene s;
  if (base.rfind("cgal:", 0) == 0) s = load_mesh_file(detail::cgal_mesh_path(base.substr(5)));
  else if (base.rfind("proc:", 0) == 0) s = detail::make_procedural(base.substr(5));
  else s = load_mesh_file(base);
  s.name = base;
  for (const auto& [name, v] : steps) {
    if (name == "subdiv") {
      s = detail::cached_loop_subdivide(s, int(v));
    } else if (name == "lod") {
      s = detail::cached_decimate(s, v);
    } else if (name == "twist" || name == "wave") {
      detail::deform(s, name, v);
    } else {
      // In float, as the scene stores it: the point of these is float range and spacing.
      const float f = float(v);
      for (Triangle& t : s.triangles)
        for (Vec3* p : {&t.v0, &t.v1, &t.v2}) *p = name == "scale" ? *p * f : *p + Vec3(f);
      s.classify();
    }
  }

  s.name = arg;
  if (!quiet && !s.excluded.empty())
    std::cerr << "warning: " << arg << ": " << s.excluded.size() << " of " << s.triangle_count()
              << " triangles have a non-finite vertex and are excluded\n";
  return s;
}

std::optional<LodSpec> lod_spec(const std::string& arg) {
  std::vector<Modifier> mods;
  std::string full = split_modifiers(arg, mods);
  LodSpec spec;
  bool any = false;
  for (const Modifier& m : mods) {
    if (m.name == "lod") {
      spec.ratio *= parse_lod(arg, m.value);
      any = true;
    } else {
      full += "@" + m.name + "=" + m.value;
    }
  }
  if (!any) return std::nullopt;
  spec.full_arg = full;
  return spec;
}

std::vector<SceneDescription> builtin_scenes() {
  std::vector<SceneDescription> out;
  try {
    for (const std::string& n : detail::cgal_mesh_names())
      out.push_back({"cgal:" + n, "mesh " + n + ".off of Debian's libcgal-demo"});
  } catch (const InputError&) {
    // Without libcgal-demo there are no cgal: scenes to list; proc: ones still work.
  }
  for (const detail::ProcInfo& p : detail::procedural_infos()) out.push_back({p.name, p.summary});
  return out;
}

std::vector<std::string> default_scenes() {
  return {"cgal:bunny00", "cgal:refined_elephant", "cgal:armadillo", "cgal:ChineseDragon-10kv", "cgal:camel",
          "cgal:fandisk"};
}

}  // namespace bvhlab
