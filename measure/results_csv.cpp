// The flattening rule of results_csv.hpp and the CSV writer.
#include "measure/results_csv.hpp"

#include <map>
#include <set>

#include "core/error.hpp"

namespace bvhlab {
namespace {

void flatten_into(const Json& v, const std::string& name, std::vector<std::pair<std::string, Json>>& out) {
  if (v.is_object()) {
    for (const auto& [k, member] : v.items()) flatten_into(member, name.empty() ? k : name + "." + k, out);
    return;
  }
  // Arrays stay one cell, as json_normalize keeps a list as one value; their JSON text
  // reads back with json.loads.
  out.emplace_back(name, v.is_array() ? Json(v.dump()) : v);
}

std::string cell_text(const Json& v) {
  if (v.is_null()) return "";
  if (v.is_string()) return v.get<std::string>();
  return v.dump();  // numbers and booleans as results.json writes them
}

void append_cell(std::string& out, const std::string& text) {
  if (text.find_first_of(",\"\r\n") == std::string::npos) {
    out += text;
    return;
  }
  out += '"';
  for (char c : text) {
    if (c == '"') out += '"';
    out += c;
  }
  out += '"';
}

}  // namespace

std::vector<std::pair<std::string, Json>> flatten_result(const Json& result, const std::string& what) {
  if (!result.is_object()) throw InputError(what + ": not a JSON object");
  std::vector<std::pair<std::string, Json>> out;
  flatten_into(result, "", out);
  std::set<std::string> seen;
  for (const auto& [name, v] : out)
    if (!seen.insert(name).second)
      throw InputError(what + ": two keys flatten to the column '" + name + "' (a key with '.' beside a nested one)");
  return out;
}

FlatTable flatten_results(const Json& results) {
  if (!results.is_array()) throw InputError("results: not a JSON array");
  FlatTable t;
  std::map<std::string, size_t> index;
  std::vector<std::vector<std::pair<std::string, Json>>> flat;
  for (size_t i = 0; i < results.size(); ++i) {
    flat.push_back(flatten_result(results[i], "results[" + std::to_string(i) + "]"));
    for (const auto& [name, v] : flat.back())
      if (index.emplace(name, t.columns.size()).second) t.columns.push_back(name);
  }
  for (auto& row : flat) {
    std::vector<Json> cells(t.columns.size());  // null: no such value in this result
    for (auto& [name, v] : row) cells[index[name]] = std::move(v);
    t.rows.push_back(std::move(cells));
  }
  return t;
}

std::string to_csv(const FlatTable& t) {
  std::string out;
  for (size_t j = 0; j < t.columns.size(); ++j) {
    if (j) out += ',';
    append_cell(out, t.columns[j]);
  }
  out += '\n';
  for (const auto& row : t.rows) {
    for (size_t j = 0; j < row.size(); ++j) {
      if (j) out += ',';
      append_cell(out, cell_text(row[j]));
    }
    out += '\n';
  }
  return out;
}

}  // namespace bvhlab
