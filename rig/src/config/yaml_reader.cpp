#include "ypsrig/rig/config/yaml_reader.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

namespace ypsrig::rig {

namespace {

SourceLocation at_mark(const std::string& file, const YAML::Mark& m) {
  if (m.is_null()) return {file, 0, 0};
  return {file, m.line + 1, m.column + 1};
}

// Keys must be scalars; `{[1, 2]: 3}` is valid YAML but never a valid ypsrig key.
std::string key_text(const std::string& file, const std::string& path, const YAML::Node& key) {
  if (!key.IsScalar())
    throw ConfigError(at_mark(file, key.Mark()), path, "a non-scalar key", "a plain key name");
  return key.Scalar();
}

std::string describe(const YAML::Node& n) {
  if (!n.IsDefined() || n.IsNull()) return "null";
  if (n.IsScalar()) return n.Scalar();
  if (n.IsSequence()) return "a list";
  if (n.IsMap()) return "a mapping";
  return "?";
}

YamlNode parse(const std::string& text, const std::string& name) {
  try {
    return YamlNode(YAML::Load(text), name, "");
  } catch (const YAML::Exception& e) {
    throw ConfigError(at_mark(name, e.mark), "", "", "valid YAML (" + e.msg + ")");
  }
}

}  // namespace

YamlNode YamlNode::load_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError({path, 0, 0}, "", "", "a readable file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse(ss.str(), path);
}

YamlNode YamlNode::load_string(const std::string& text, const std::string& name) {
  return parse(text, name);
}

YamlNode::YamlNode(YAML::Node node, std::string file, std::string path)
    : node_(std::move(node)), file_(std::move(file)), path_(std::move(path)) {
  const auto dot = path_.find_last_of('.');
  key_ = dot == std::string::npos ? path_ : path_.substr(dot + 1);
}

SourceLocation YamlNode::location() const {
  return at_mark(file_, node_.Mark());
}

void YamlNode::fail(const std::string& expected) const {
  throw ConfigError(location(), path_, describe(node_), expected);
}

std::string YamlNode::scalar_text() const {
  return node_.IsScalar() ? node_.Scalar() : "";
}

void YamlNode::expect_map() const {
  if (!node_.IsMap()) fail("a mapping");
}

void YamlNode::expect_keys(std::initializer_list<const char*> allowed) const {
  expect_map();
  for (const auto& kv : node_) {
    const std::string key = key_text(file_, path_, kv.first);
    const bool ok =
        std::any_of(allowed.begin(), allowed.end(), [&](const char* a) { return key == a; });
    if (!ok) {
      std::string list;
      for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
      throw ConfigError(at_mark(file_, kv.first.Mark()), path_.empty() ? key : path_ + "." + key,
                        key, "one of the keys: " + list);
    }
  }
}

bool YamlNode::has(const std::string& key) const {
  if (!node_.IsMap()) return false;
  for (const auto& kv : node_)
    if (key_text(file_, path_, kv.first) == key) return true;
  return false;
}

std::optional<YamlNode> YamlNode::find(const std::string& key) const {
  if (!has(key)) return std::nullopt;
  return YamlNode(node_[key], file_, path_.empty() ? key : path_ + "." + key);
}

YamlNode YamlNode::at(const std::string& key) const {
  expect_map();
  auto n = find(key);
  if (!n)
    throw ConfigError(location(), path_.empty() ? key : path_ + "." + key, "",
                      "the required key '" + key + "'");
  return *n;
}

std::vector<YamlNode> YamlNode::items() const {
  if (!node_.IsSequence()) fail("a list");
  std::vector<YamlNode> out;
  for (std::size_t i = 0; i < node_.size(); ++i)
    out.emplace_back(node_[i], file_, path_ + "[" + std::to_string(i) + "]");
  return out;
}

std::vector<std::pair<std::string, YamlNode>> YamlNode::entries() const {
  expect_map();
  std::vector<std::pair<std::string, YamlNode>> out;
  for (const auto& kv : node_) {
    const std::string key = key_text(file_, path_, kv.first);
    out.emplace_back(key, YamlNode(kv.second, file_, path_.empty() ? key : path_ + "." + key));
  }
  return out;
}

double YamlNode::as_double(const std::string& expected) const {
  if (!node_.IsScalar()) fail(expected);
  const std::string& s = node_.Scalar();
  double v = 0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || ptr != s.data() + s.size() || !std::isfinite(v)) fail(expected);
  return v;
}

long long YamlNode::as_int(const std::string& expected) const {
  if (!node_.IsScalar()) fail(expected);
  const std::string& s = node_.Scalar();
  long long v = 0;
  int base = 10;
  const char* b = s.data();
  if (s.size() > 2 && s[0] == '0' && (s[1] == 'x' || s[1] == 'X')) {
    base = 16;
    b += 2;
  }
  const auto [ptr, ec] = std::from_chars(b, s.data() + s.size(), v, base);
  if (ec != std::errc() || ptr != s.data() + s.size() || b == s.data() + s.size()) fail(expected);
  return v;
}

bool YamlNode::as_bool() const {
  if (node_.IsScalar()) {
    const std::string& s = node_.Scalar();
    if (s == "true" || s == "yes" || s == "on") return true;
    if (s == "false" || s == "no" || s == "off") return false;
  }
  fail("true or false");
}

std::string YamlNode::as_string(const std::string& expected) const {
  if (!node_.IsScalar()) fail(expected);
  return node_.Scalar();
}

std::vector<double> YamlNode::as_doubles(std::size_t count, const std::string& expected) const {
  if (!node_.IsSequence() || (count != 0 && node_.size() != count)) fail(expected);
  std::vector<double> out;
  for (const auto& item : items()) out.push_back(item.as_double(expected));
  return out;
}

double YamlNode::get_double(const std::string& key, const std::string& expected) const {
  return at(key).as_double(expected);
}
double YamlNode::get_double(const std::string& key, double fallback,
                            const std::string& expected) const {
  auto n = find(key);
  return n ? n->as_double(expected) : fallback;
}
long long YamlNode::get_int(const std::string& key, long long fallback) const {
  auto n = find(key);
  return n ? n->as_int() : fallback;
}
std::string YamlNode::get_string(const std::string& key) const {
  return at(key).as_string();
}
std::string YamlNode::get_string(const std::string& key, const std::string& fallback) const {
  auto n = find(key);
  return n ? n->as_string() : fallback;
}

}  // namespace ypsrig::rig
