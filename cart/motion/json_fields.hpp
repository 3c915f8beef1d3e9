// Reading JSON files of this component with errors that name the file, the field path and what
// was expected. Field lookups throw FieldError, which the public parse functions catch and turn
// into a Status; no exception leaves the component.
#pragma once

#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

#include "soi/common/geometry/transform.hpp"

namespace soi::cart::motion::json_fields {

using Json = nlohmann::json;

struct FieldError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

inline const Json& Get(const Json& obj, const std::string& path, const char* key) {
  if (!obj.is_object()) throw FieldError(path + ": expected an object");
  const auto it = obj.find(key);
  if (it == obj.end()) throw FieldError((path.empty() ? "" : path + ".") + key + ": missing");
  return *it;
}

inline std::string Sub(const std::string& path, const char* key) {
  return path.empty() ? key : path + "." + key;
}

inline double Number(const Json& obj, const std::string& path, const char* key) {
  const Json& v = Get(obj, path, key);
  if (!v.is_number())
    throw FieldError(Sub(path, key) + ": expected a number, got " + v.type_name());
  return v.get<double>();
}

inline long long Integer(const Json& obj, const std::string& path, const char* key, long long lo,
                         long long hi) {
  const Json& v = Get(obj, path, key);
  if (!v.is_number_integer()) {
    throw FieldError(Sub(path, key) + ": expected an integer, got " + v.type_name());
  }
  const long long x = v.get<long long>();
  if (x < lo || x > hi) {
    throw FieldError(Sub(path, key) + ": " + std::to_string(x) + " is outside [" +
                     std::to_string(lo) + ", " + std::to_string(hi) + "]");
  }
  return x;
}

inline std::string String(const Json& obj, const std::string& path, const char* key) {
  const Json& v = Get(obj, path, key);
  if (!v.is_string())
    throw FieldError(Sub(path, key) + ": expected a string, got " + v.type_name());
  return v.get<std::string>();
}

inline const Json& Array(const Json& obj, const std::string& path, const char* key) {
  const Json& v = Get(obj, path, key);
  if (!v.is_array()) throw FieldError(Sub(path, key) + ": expected an array, got " + v.type_name());
  return v;
}

inline geom::Vec2d Point(const Json& v, const std::string& path) {
  if (!v.is_array() || v.size() != 2 || !v[0].is_number() || !v[1].is_number()) {
    throw FieldError(path + ": expected a point [x, y]");
  }
  geom::Vec2d p(v[0].get<double>(), v[1].get<double>());
  if (!std::isfinite(p.x()) || !std::isfinite(p.y())) throw FieldError(path + ": not finite");
  return p;
}

inline Json PointJson(const geom::Vec2d& p) {
  return Json::array({p.x(), p.y()});
}

}  // namespace soi::cart::motion::json_fields
