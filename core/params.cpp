// The one parser of stage and scene parameters: see params.hpp.
#include "core/params.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <sstream>

#include "core/error.hpp"
#include "core/strings.hpp"

namespace bvhlab {
namespace {

enum class NumberText { Ok, NotANumber, OutOfRange };

// The whole text as a number: a leading '+' allowed, nothing after it. An integer
// parameter takes digits only: "32", never "32.0" or "3.2e1" (docs/cli.md, one rule for
// the CLI, pipelines, experiment files and Python).
NumberText parse_number(const std::string& text, bool integer, double& out) {
  const char* b = text.data();
  const char* e = b + text.size();
  if (b != e && *b == '+') ++b;
  if (b == e) return NumberText::NotANumber;
  if (integer && !std::all_of(b, e, [](char c) { return c >= '0' && c <= '9'; })) return NumberText::NotANumber;
  auto [p, ec] = std::from_chars(b, e, out);
  if (p != e) return NumberText::NotANumber;
  if (ec == std::errc::result_out_of_range) return NumberText::OutOfRange;
  return ec == std::errc() ? NumberText::Ok : NumberText::NotANumber;
}

}  // namespace

std::string format_number(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

std::string ParamInfo::range_text() const {
  if (type == ParamType::Choice) return join(choices, "|");
  return format_number(lo) + ".." + (hi_text.empty() ? format_number(hi) : hi_text);
}

nlohmann::ordered_json params_json(const std::vector<ParamInfo>& params) {
  nlohmann::ordered_json all = nlohmann::ordered_json::array();
  for (const ParamInfo& p : params) {
    const char* type = p.type == ParamType::Integer ? "integer" : p.type == ParamType::Number ? "number" : "choice";
    all.push_back({{"name", p.name}, {"type", type}, {"default", p.default_text}, {"range", p.range_text()}, {"help", p.help}});
  }
  return all;
}

std::map<std::string, std::string> split_key_values(const std::string& text, const std::string& owner) {
  std::map<std::string, std::string> kv;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    item = trim(item);
    const auto eq = item.find('=');
    if (item.empty() || eq == std::string::npos || eq == 0)
      throw InputError(owner + ": parameter '" + item + "' is not of the form key=value");
    const std::string k = trim(item.substr(0, eq));
    if (kv.count(k)) throw InputError(owner + ": key '" + k + "' given twice");
    kv[k] = trim(item.substr(eq + 1));
  }
  return kv;
}

ParamReader::ParamReader(std::string owner, std::map<std::string, std::string> values)
    : owner_(std::move(owner)), values_(std::move(values)) {}

const std::string* ParamReader::take(const std::string& key) {
  auto it = values_.find(key);
  if (it == values_.end()) return nullptr;
  used_[key] = true;
  return &it->second;
}

double ParamReader::number(const ParamInfo& p) { return number(p, p.hi); }

double ParamReader::number(const ParamInfo& p, double hi) {
  double v = 0;
  const std::string* s = take(p.name);
  const std::string& text = s ? *s : p.default_text;
  const bool integer = p.type == ParamType::Integer;
  const NumberText read = parse_number(text, integer, v);
  const bool ok = read == NumberText::Ok && std::isfinite(v) && v >= p.lo && v <= hi;
  if (!ok) {
    ParamInfo shown = p;
    shown.hi = hi;
    shown.hi_text.clear();
    // What is wrong with the text, then what is expected.
    const std::string why = read == NumberText::OutOfRange ? " is beyond what a double holds"
                            : read == NumberText::NotANumber ? (integer ? " is not an integer" : " is not a number")
                                                             : " is out of range";
    throw InputError(owner_ + ": " + p.name + "=" + text + why + "; expected " +
                     (integer ? "an integer in " : "a number in ") + shown.range_text());
  }
  if (integer) resolved_[p.name] = static_cast<uint64_t>(v);
  else resolved_[p.name] = static_cast<float>(v);
  return v;
}

std::string ParamReader::choice(const ParamInfo& p) {
  const std::string* s = take(p.name);
  const std::string v = s ? *s : p.default_text;
  if (std::find(p.choices.begin(), p.choices.end(), v) == p.choices.end())
    throw InputError(owner_ + ": " + p.name + "=" + v + " is not valid; expected one of " + p.range_text());
  resolved_[p.name] = v;
  return v;
}

void ParamReader::finish(const std::vector<ParamInfo>& all) const {
  for (const auto& [k, v] : values_) {
    if (used_.count(k)) continue;
    std::vector<std::string> valid;
    for (const ParamInfo& p : all) valid.push_back(p.name);
    throw InputError(owner_ + ": unknown key '" + k + "'; " +
                     (valid.empty() ? "it takes no parameters" : "valid keys: " + join(valid, ", ")));
  }
}

}  // namespace bvhlab
