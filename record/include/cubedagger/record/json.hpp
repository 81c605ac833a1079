#pragma once
// JSON for the metadata of session files, exports and run folders (method parameters, robomimic
// env_args, run.json, study.json), through nlohmann::json (Debian's nlohmann-json3-dev): a strict
// RFC 8259 parser and a writer whose numbers do not depend on the C locale and read back bit for
// bit. Object keys are kept sorted. The helpers below add what the files need on top: errors that
// name the file and the member, and the non-finite numbers JSON lacks.

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

namespace cubedagger::record {

using Json = nlohmann::json;

/// Parse a whole text; throws std::runtime_error naming `origin` and the byte offset of the
/// error. Rejects everything RFC 8259 rejects (hexadecimal or leading-zero numbers, infinities,
/// control characters in strings, malformed or unpaired \u escapes, trailing text).
Json json_parse(const std::string& text, const std::string& origin = "JSON text");

/// Compact text (indent < 0) or text indented by `indent` spaces with a final newline. Strings
/// that are not valid UTF-8 are written with U+FFFD in place of the bad bytes, never thrown on.
std::string json_dump(const Json& value, int indent = -1);

/// A number as JSON: finite values as numbers, infinities and NaN as the strings "inf", "-inf"
/// and "nan", which json_number() reads back.
Json json_value(double v);

/// The member `key` of an object, or a null value when `value` is no object or lacks it.
const Json& json_member(const Json& value, const std::string& key);

/// Typed reads; each throws std::runtime_error naming `what` and the expected type on a mismatch.
double json_number(const Json& value, const std::string& what = "value");
std::int64_t json_int(const Json& value, const std::string& what = "value");
bool json_bool(const Json& value, const std::string& what = "value");
const std::string& json_string(const Json& value, const std::string& what = "value");
const Json& json_array(const Json& value, const std::string& what = "value");
const Json& json_object(const Json& value, const std::string& what = "value");

}  // namespace cubedagger::record
