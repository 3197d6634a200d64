#pragma once
// Strict YAML helpers shared by the project's file readers. Every
// failure throws E with "<source>: <key>: <what>", so a user can find and fix the line.
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <sstream>
#include <string>
#include <string_view>

namespace ishot::config::yaml_util {

template <typename E>
void reject_unknown_keys(const YAML::Node& map, std::initializer_list<std::string_view> known,
                         const std::string& where) {
  if (!map.IsMap()) throw E(where + ": expected a mapping");
  for (const auto& item : map) {
    const auto key = item.first.as<std::string>();
    bool ok = false;
    for (const std::string_view k : known) ok = ok || key == k;
    if (!ok) {
      std::string list;
      for (const std::string_view k : known) list += (list.empty() ? "" : ", ") + std::string(k);
      throw E(where + ": unknown key '" + key + "' (known: " + list + ")");
    }
  }
}

template <typename E>
YAML::Node require(const YAML::Node& map, const std::string& key, const std::string& where) {
  const YAML::Node n = map[key];
  if (!n) throw E(where + ": missing key '" + key + "'");
  return n;
}

template <typename T, typename E>
T scalar(const YAML::Node& map, const std::string& key, const std::string& where) {
  const YAML::Node n = require<E>(map, key, where);
  try {
    return n.as<T>();
  } catch (const YAML::Exception&) {
    throw E(where + "." + key + ": not a valid value: '" + (n.IsScalar() ? n.Scalar() : "?") + "'");
  }
}

// The whole file as text; a file that cannot be opened throws E("<path>: cannot open the file").
template <typename E>
std::string read_text(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw E(path.string() + ": cannot open the file");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace ishot::config::yaml_util
