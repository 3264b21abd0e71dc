// YamlNode — checked access to a yaml-cpp document, with file:line:column in
// every error. All YAML loaders (sensor, calibration, rig, register maps,
// procedures) read through this one helper, so errors look the same everywhere.
//
// Lifecycle: YamlNode is a cheap value (yaml-cpp nodes are shared handles); it
// keeps the file name for messages. Errors: ConfigError.
#pragma once

#include <yaml-cpp/yaml.h>

#include <initializer_list>
#include <optional>
#include <string>
#include <vector>

#include "ypsrig/rig/config/config_error.hpp"

namespace ypsrig::rig {

class YamlNode {
 public:
  // Parses a file; a syntax error becomes a ConfigError at the parser's mark.
  static YamlNode load_file(const std::string& path);
  static YamlNode load_string(const std::string& text, const std::string& name);

  YamlNode(YAML::Node node, std::string file, std::string path);

  const YAML::Node& raw() const { return node_; }
  const std::string& file() const { return file_; }
  // Dotted path from the document root, e.g. "units[2].f_mm".
  const std::string& path() const { return path_; }
  SourceLocation location() const;

  bool is_map() const { return node_.IsMap(); }
  bool is_sequence() const { return node_.IsSequence(); }
  bool is_scalar() const { return node_.IsScalar(); }
  std::string scalar_text() const;

  // Throws unless this is a mapping whose keys are all in `allowed`.
  void expect_keys(std::initializer_list<const char*> allowed) const;
  void expect_map() const;
  bool has(const std::string& key) const;
  YamlNode at(const std::string& key) const;  // throws when missing
  std::optional<YamlNode> find(const std::string& key) const;
  std::vector<YamlNode> items() const;                            // throws unless a sequence
  std::vector<std::pair<std::string, YamlNode>> entries() const;  // throws unless a map

  // Scalars, with a description of what was expected for the message.
  double as_double(const std::string& expected = "a number") const;
  long long as_int(const std::string& expected = "an integer") const;
  bool as_bool() const;
  std::string as_string(const std::string& expected = "a string") const;
  std::vector<double> as_doubles(std::size_t count, const std::string& expected) const;

  // Shorthands: required / optional keys of a mapping.
  double get_double(const std::string& key, const std::string& expected = "a number") const;
  double get_double(const std::string& key, double fallback,
                    const std::string& expected = "a number") const;
  long long get_int(const std::string& key, long long fallback) const;
  std::string get_string(const std::string& key) const;
  std::string get_string(const std::string& key, const std::string& fallback) const;

  [[noreturn]] void fail(const std::string& expected) const;

 private:
  YAML::Node node_;
  std::string file_;
  std::string path_;
  std::string key_;  // last path element, for messages
};

}  // namespace ypsrig::rig
