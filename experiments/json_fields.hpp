// Typed reads of a JSON object from a user's file (experiment files): a missing field
// gives its default; a field of the wrong type or out of range is an InputError whose
// one line names the file and the field ("exp.json: threads[0]: expected an integer in
// 0..1024, got -1"), never a JSON library exception.
#pragma once

#include <initializer_list>
#include <span>
#include <string>
#include <vector>

#include "measure/report.hpp"

namespace bvhlab {

class JsonFields {
 public:
  // `where` names the object: "exp.json" or "exp.json: animation".
  JsonFields(const Json& obj, std::string where);

  // Every key must be one of these.
  void only(std::initializer_list<const char*> keys) const { only(std::span(keys.begin(), keys.size())); }
  void only(std::span<const char* const> keys) const;
  bool has(const char* key) const { return obj_.contains(key); }
  const Json& at(const char* key) const { return obj_.at(key); }
  std::string where(const std::string& key) const { return where_ + ": " + key; }

  std::string text(const char* key, const std::string& def) const;
  bool flag(const char* key, bool def) const;
  long long integer(const char* key, long long def, long long lo, long long hi) const;
  double number(const char* key, double def, double lo, double hi) const;
  // A value or a non-empty list of values.
  std::vector<std::string> texts(const char* key) const;
  std::vector<long long> integers(const char* key, long long lo, long long hi) const;

  // The same checks on a value that is not a field of this object.
  static long long integer_value(const Json& v, const std::string& where, long long lo, long long hi);
  static std::string text_value(const Json& v, const std::string& where);

 private:
  std::vector<const Json*> list(const char* key, const char* what) const;
  const Json& obj_;
  std::string where_;
};

}  // namespace bvhlab
