// The small string helpers of the parameter and pipeline parsers (core/params.cpp,
// builders/registry.cpp).
#pragma once

#include <string>
#include <vector>

namespace bvhlab {

// s without its leading and trailing blanks (spaces and tabs); "" when it is all blank.
inline std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t") - b + 1);
}

// The items of v with sep between them: join({"a", "b"}, ", ") is "a, b".
inline std::string join(const std::vector<std::string>& v, const std::string& sep) {
  std::string s;
  for (size_t i = 0; i < v.size(); ++i) s += (i ? sep : "") + v[i];
  return s;
}

}  // namespace bvhlab
