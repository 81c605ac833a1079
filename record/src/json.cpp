#include "cubedagger/record/json.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

namespace cubedagger::record {
namespace {

[[noreturn]] void type_error(const std::string& what, const char* expected, const Json& got) {
  throw std::runtime_error(what + ": expected a JSON " + expected + ", found " + got.type_name());
}

}  // namespace

Json json_parse(const std::string& text, const std::string& origin) {
  try {
    return Json::parse(text);
  } catch (const Json::parse_error& e) {
    // e.what() reads "[json.exception.parse_error.101] parse error at line 1, column 5: ...".
    std::string why = e.what();
    if (auto p = why.find("] "); p != std::string::npos) why = why.substr(p + 2);
    throw std::runtime_error(origin + ": invalid JSON at offset " + std::to_string(e.byte) + ": " +
                             why);
  }
}

std::string json_dump(const Json& value, int indent) {
  std::string out = value.dump(indent, ' ', false, Json::error_handler_t::replace);
  if (indent >= 0) out += '\n';
  return out;
}

Json json_value(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  return v;
}

const Json& json_member(const Json& value, const std::string& key) {
  static const Json null_value;
  if (!value.is_object()) return null_value;
  auto it = value.find(key);
  return it == value.end() ? null_value : *it;
}

double json_number(const Json& value, const std::string& what) {
  if (value.is_string()) {
    const auto& s = value.get_ref<const std::string&>();
    if (s == "inf") return std::numeric_limits<double>::infinity();
    if (s == "-inf") return -std::numeric_limits<double>::infinity();
    if (s == "nan") return std::numeric_limits<double>::quiet_NaN();
  }
  if (!value.is_number()) type_error(what, "number", value);
  return value.get<double>();
}

std::int64_t json_int(const Json& value, const std::string& what) {
  if (value.is_number_integer() && !value.is_number_unsigned()) return value.get<std::int64_t>();
  if (value.is_number_unsigned()) {
    const auto u = value.get<std::uint64_t>();
    if (u > std::uint64_t(std::numeric_limits<std::int64_t>::max()))
      throw std::runtime_error(what + ": the integer " + std::to_string(u) + " is too large");
    return std::int64_t(u);
  }
  // Integers that older files wrote as doubles (e.g. 3.0) are accepted when exact.
  const double v = json_number(value, what);
  if (!std::isfinite(v) || v != std::floor(v) || std::fabs(v) > 9.007199254740992e15)
    throw std::runtime_error(what + ": expected an integer, found " + value.dump());
  return std::int64_t(v);
}

bool json_bool(const Json& value, const std::string& what) {
  if (!value.is_boolean()) type_error(what, "boolean", value);
  return value.get<bool>();
}

const std::string& json_string(const Json& value, const std::string& what) {
  if (!value.is_string()) type_error(what, "string", value);
  return value.get_ref<const std::string&>();
}

const Json& json_array(const Json& value, const std::string& what) {
  if (!value.is_array()) type_error(what, "array", value);
  return value;
}

const Json& json_object(const Json& value, const std::string& what) {
  if (!value.is_object()) type_error(what, "object", value);
  return value;
}

}  // namespace cubedagger::record
