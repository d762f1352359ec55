// `bvhlab advise SCENE --rays N`: the cheapest pipeline for a ray budget.
#include <memory>

#include "tools/advise.hpp"
#include "cli/common.hpp"

namespace bvhlab::cli {

void add_advise(Commands& c) {
  auto o = std::make_shared<AdviseCliOptions>();
  Command& cmd =
      c.add_with_scene("advise", "cheapest pipeline for a ray budget: build + N x per-ray cost, measured on a sample", o->scene);
  CLI::App* a = cmd.app;
  a->add_option("--rays", o->rays, "rays to be traced: a count, k/M/G suffixes allowed (2.1M)")->required();
  a->add_option("--ray-set", o->options.ray_set, "the kind of rays: primary, shadow, diffuse, ao, random");
  a->add_option("--builders", o->pipelines, "comma-separated pipelines (default: every builder, lbvh+treelet, binned_sah+treelet)");
  a->add_flag("--all", o->all, "also sweep_sah and embree_high on scenes above 200k triangles");
  add_threads(a, o->options.threads, "build threads; tracing is timed on 1 thread");
  a->add_option("--sample-width", o->options.sample_width, "the sample: this many primary rays per side (default 64)")
      ->check(CLI::Range(1, 4096));
  a->add_flag("--no-cache", [o](int64_t) { o->options.cache = false; }, "measure again, ignoring cached measurements");
  add_json(a, o->json_out, "the advice (bvhlab.advice/1)");
  add_quiet(a, o->quiet);
  cmd.run = [o] {
    check_output_file(o->json_out, "--json");
    return cmd_advise(*o);
  };
}

}  // namespace bvhlab::cli
