// Pieces of the result JSON (docs/results-schema.md, `bvhlab.result/1`) shared by every
// command that writes one, so build, eval and run agree field for field.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "core/executor.hpp"
#include "core/scene.hpp"
#include "core/tree.hpp"

namespace bvhlab {

using Json = nlohmann::ordered_json;

inline constexpr const char* kResultSchema = "bvhlab.result/1";
inline constexpr const char* kResultsSchema = "bvhlab.results/1";

// {version, git_commit, compiler, flags, cpu, threads}: the threads that ran, and
// threads_requested where fewer ran than asked (warned once per count on stderr).
Json tool_json(const Executor& exec);
void warn_if_fewer_threads(const Executor& exec);
Json scene_json(const Scene& scene);
std::string cpu_name();
size_t peak_rss_bytes();            // getrusage ru_maxrss, in bytes

// Writes JSON to `path` atomically ("-" = stdout), two-space indented.
void write_json(const std::string& path, const Json& j);
// Reads a JSON file; InputError naming the file when it cannot be opened or parsed.
Json read_json_file(const std::string& path);

}  // namespace bvhlab

namespace bvhlab {
// metrics::tree_stats as the result's "tree" object
Json tree_json(const Tree& tree);
}  // namespace bvhlab
