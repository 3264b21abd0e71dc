// YamlNode — checked access to a yaml-cpp document, with file:line:column in
// every error. All YAML loaders (sensor, calibration, rig, register maps,
// procedures) read through this one helper, so errors look the same everywhere.
//
// Before a document is built, one screening pass over the parser's events
// refuses what yaml-cpp would accept silently or at any cost: a key given twice
// in one mapping (the error names both places), more than kMaxYamlNodes nodes
// with aliases expanded (an alias bomb, a huge list), a file over kMaxYamlBytes.
// Unknown keys get a "did you mean" when a known key is a small edit away.
//
// Lifecycle: YamlNode is a cheap value (yaml-cpp nodes are shared handles); it
// keeps the file name for messages. Errors: ConfigError.
#pragma once

#include <yaml-cpp/yaml.h>

#include <initializer_list>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "ypsrig/rig/config/config_error.hpp"

namespace ypsrig::rig {

// Bounds of one YAML document (README, "Reliability"). A procedure of
// max_poses list poses needs about 6 nodes per pose; larger plans belong in a
// CSV pose plan.
inline constexpr std::size_t kMaxYamlNodes = 1'000'000;
inline constexpr std::size_t kMaxYamlBytes = 32u << 20;

// The known key closest to `key` when it is a plausible typo (edit distance
// at most 2, and less than half the key's length); empty otherwise.
std::string closest_key(const std::string& key, const std::vector<std::string>& known);

class YamlNode {
 public:
  // Parses a file; a syntax error becomes a ConfigError at the parser's mark.
  static YamlNode load_file(const std::string& path);
  static YamlNode load_string(const std::string& text, const std::string& name);

  YamlNode(YAML::Node node, std::string file, std::string path);
  YamlNode(const YamlNode&) = default;
  YamlNode(YamlNode&&) = default;
  // Rebinds this handle to o's node. (YAML::Node's own operator= writes o's
  // content INTO the node this one refers to, i.e. into the document.)
  YamlNode& operator=(const YamlNode& o) {
    if (this != &o) {
      node_.reset(o.node_);
      file_ = o.file_;
      path_ = o.path_;
      key_ = o.key_;
    }
    return *this;
  }
  YamlNode& operator=(YamlNode&& o) { return *this = static_cast<const YamlNode&>(o); }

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
  // A keyword scalar mapped to its value; `expected` names the keywords for
  // the message when it is none of them.
  template <class T>
  T as_choice(std::initializer_list<std::pair<const char*, T>> choices,
              const std::string& expected) const {
    const std::string s = as_string();
    for (const auto& [keyword, value] : choices)
      if (s == keyword) return value;
    fail(expected);
  }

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
