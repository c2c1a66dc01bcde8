#pragma once
// How every tool writes its JSON reports and summaries: nlohmann-json with the keys in insertion order, indented by
// two spaces (so `grep '"key": value'` still finds a field). JSON has no NaN or infinity:
// a non-finite number is written as null. Strings are escaped; invalid UTF-8 is replaced
// (U+FFFD) rather than failing the whole file. Readers get null for a missing or damaged
// file, and a fallback for a missing or null number.
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

namespace harrier::config {

using Json = nlohmann::ordered_json;

/// The document as text, with a final newline.
inline std::string JsonText(const Json& json) {
  return json.dump(2, ' ', false, Json::error_handler_t::replace) + "\n";
}

/// Writes JsonText(json) to `path`; false when it cannot.
inline bool WriteJsonFile(const std::string& path, const Json& json) {
  std::ofstream out(path);
  out << JsonText(json);
  out.close();
  return static_cast<bool>(out);
}

/// The document in `path`, or null when the file is missing or is not JSON.
inline Json ReadJsonFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) return nullptr;
  Json json = Json::parse(in, nullptr, /*allow_exceptions=*/false);
  return json.is_discarded() ? Json() : json;
}

/// json[key] as a double; `fallback` when `json` is no object, has no such key, or the
/// value is not a number (null, i.e. non-finite when written, included).
inline double NumberOr(const Json& json, const std::string& key, double fallback) {
  if (!json.is_object()) return fallback;
  const auto it = json.find(key);
  return it != json.end() && it->is_number() ? it->get<double>() : fallback;
}

}  // namespace harrier::config
