// Parameters of pipeline stages (builders, passes) and procedural scenes, each
// described once: name, type, range and help beside the Config field it sets, its
// default being that field's default. The same description is what the one parser
// checks (`k=v` text of a stage), what `bvhlab builders` prints, and what a sweep's
// values are checked against, so a key cannot say one thing in one place and another
// elsewhere.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

namespace bvhlab {

enum class ParamType { Integer, Number, Choice };

// What is printed and checked of one parameter.
struct ParamInfo {
  std::string name;
  ParamType type = ParamType::Integer;
  double lo = 0, hi = 0;             // Integer, Number
  std::string hi_text;               // a bound named by another key ("max_leaf_size"), else empty
  std::vector<std::string> choices;  // Choice
  std::string default_text;
  std::string help;

  std::string range_text() const;  // "4..256", "1..max_leaf_size", "sah|none"
};

// Parameters as `bvhlab builders --json` writes them: [{name, type, default, range, help}].
nlohmann::ordered_json params_json(const std::vector<ParamInfo>& params);

// `k=v,k=v` of one stage or scene, keys and values trimmed. InputError naming `owner`
// on an item that is not key=value or a key given twice.
std::map<std::string, std::string> split_key_values(const std::string& text, const std::string& owner);

// Reads the values of one stage (or scene) by their descriptions: the value given,
// else the default; each checked against its range, with a message naming the owner,
// key and range. Remembers the resolved values for the result JSON; finish() rejects
// any key no description asked for, naming the valid ones.
class ParamReader {
 public:
  ParamReader(std::string owner, std::map<std::string, std::string> values);

  // Integer and Number parameters; `hi` overrides the description's bound (a bound
  // that depends on another key's value).
  double number(const ParamInfo& p);
  double number(const ParamInfo& p, double hi);
  std::string choice(const ParamInfo& p);
  void finish(const std::vector<ParamInfo>& all) const;

  const std::string& owner() const { return owner_; }
  const nlohmann::ordered_json& resolved() const { return resolved_; }

 private:
  const std::string* take(const std::string& key);
  std::string owner_;
  std::map<std::string, std::string> values_;
  std::map<std::string, bool> used_;
  nlohmann::ordered_json resolved_ = nlohmann::ordered_json::object();
};

// A parameter bound to a field of a Config C.
template <class C>
struct Param {
  ParamInfo info;
  std::function<void(C&, ParamReader&)> read;
};

std::string format_number(double v);

// An unsigned integer field in [lo, hi]; `hi_of`, when given, bounds it by the value of
// another field read before it (its name in `hi_name`).
template <class C, class T>
Param<C> integer_param(T C::*field, std::string name, T lo, T hi, std::string help,
                       std::function<T(const C&)> hi_of = nullptr, std::string hi_name = "") {
  static_assert(std::is_integral_v<T>);
  ParamInfo info{std::move(name), ParamType::Integer, double(lo), double(hi), std::move(hi_name), {},
                 std::to_string(C{}.*field), std::move(help)};
  return {info, [field, info, hi_of](C& c, ParamReader& r) {
            c.*field = static_cast<T>(hi_of ? r.number(info, double(hi_of(c))) : r.number(info));
          }};
}

// A float field in [lo, hi].
template <class C>
Param<C> number_param(float C::*field, std::string name, float lo, float hi, std::string help) {
  ParamInfo info{std::move(name), ParamType::Number, double(lo), double(hi), "", {}, format_number(C{}.*field),
                 std::move(help)};
  return {info, [field, info](C& c, ParamReader& r) { c.*field = static_cast<float>(r.number(info)); }};
}

// A field of any type (an enum, a bool) set from one of named choices.
template <class C, class T>
Param<C> choice_param(T C::*field, std::string name, std::vector<std::pair<std::string, T>> choices, std::string help) {
  ParamInfo info{std::move(name), ParamType::Choice, 0, 0, "", {}, "", std::move(help)};
  for (const auto& [text, value] : choices) {
    info.choices.push_back(text);
    if (value == C{}.*field) info.default_text = text;
  }
  return {info, [field, info, choices](C& c, ParamReader& r) {
            const std::string v = r.choice(info);
            for (const auto& [text, value] : choices)
              if (text == v) c.*field = value;
          }};
}

// The parameters of a field that is itself a Config (CommonConfig inside a builder's).
template <class C, class Sub>
std::vector<Param<C>> nested_params(Sub C::*field, const std::vector<Param<Sub>>& sub) {
  std::vector<Param<C>> out;
  for (const Param<Sub>& p : sub)
    out.push_back({p.info, [field, read = p.read](C& c, ParamReader& r) { read(c.*field, r); }});
  return out;
}

template <class C>
std::vector<ParamInfo> param_infos(const std::vector<Param<C>>& ps) {
  std::vector<ParamInfo> out;
  for (const Param<C>& p : ps) out.push_back(p.info);
  return out;
}

// Reads every parameter into a default Config, then rejects unknown keys.
template <class C>
C read_params(const std::vector<Param<C>>& ps, ParamReader& r) {
  C c{};
  for (const Param<C>& p : ps) p.read(c, r);
  r.finish(param_infos(ps));
  return c;
}

}  // namespace bvhlab
