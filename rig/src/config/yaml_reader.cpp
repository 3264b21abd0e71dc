#include "ypsrig/rig/config/yaml_reader.hpp"

#include <yaml-cpp/eventhandler.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <map>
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

// A first pass over the parser's events, before any node is built: it counts
// the nodes the document expands to (an alias counts as the whole subtree it
// names, so an alias bomb is refused after kMaxYamlNodes, not after gigabytes)
// and refuses a key given twice in one mapping (yaml-cpp keeps one silently).
class DocumentScreen final : public YAML::EventHandler {
 public:
  explicit DocumentScreen(const std::string& file) : file_(file) {}

  void OnDocumentStart(const YAML::Mark&) override {}
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark& m, YAML::anchor_t anchor) override {
    const std::size_t start = begin_node(m, nullptr);
    end_node(anchor, start);
  }
  void OnAlias(const YAML::Mark& m, YAML::anchor_t anchor) override {
    begin_node(m, nullptr);
    const auto it = anchor_sizes_.find(anchor);
    add_nodes(m, it == anchor_sizes_.end() ? 0 : it->second - 1);
  }
  void OnScalar(const YAML::Mark& m, const std::string&, YAML::anchor_t anchor,
                const std::string& value) override {
    const std::size_t start = begin_node(m, &value);
    end_node(anchor, start);
  }
  void OnSequenceStart(const YAML::Mark& m, const std::string&, YAML::anchor_t anchor,
                       YAML::EmitterStyle::value) override {
    open(m, anchor, false);
  }
  void OnSequenceEnd() override { close(); }
  void OnMapStart(const YAML::Mark& m, const std::string&, YAML::anchor_t anchor,
                  YAML::EmitterStyle::value) override {
    open(m, anchor, true);
  }
  void OnMapEnd() override { close(); }

 private:
  struct Frame {
    bool is_map;
    YAML::anchor_t anchor;
    std::size_t start;  // nodes_ when the collection began
    std::string path;
    bool next_is_key = true;  // maps alternate key, value
    std::string child_path;   // path of the value that follows a key
    std::size_t items = 0;
    std::map<std::string, YAML::Mark> keys;
  };

  void add_nodes(const YAML::Mark& m, std::size_t n) {
    nodes_ += n;
    if (nodes_ > kMaxYamlNodes)
      throw ConfigError(at_mark(file_, m), path_here(),
                        "more than " + std::to_string(kMaxYamlNodes) + " nodes (aliases expanded)",
                        "a document of at most " + std::to_string(kMaxYamlNodes) + " YAML nodes");
  }

  std::string path_here() const { return stack_.empty() ? "" : stack_.back().path; }

  // A node begins at the current position of its parent: a key of a map, a
  // value of a map or an item of a list. Returns nodes_ before this node.
  std::size_t begin_node(const YAML::Mark& m, const std::string* scalar,
                         std::string* path = nullptr) {
    const std::size_t start = nodes_;
    add_nodes(m, 1);
    std::string here;
    if (!stack_.empty()) {
      Frame& f = stack_.back();
      if (!f.is_map) {
        here = f.path + "[" + std::to_string(f.items++) + "]";
      } else if (f.next_is_key) {
        f.next_is_key = false;
        f.child_path = f.path;
        if (scalar) {
          f.child_path = f.path.empty() ? *scalar : f.path + "." + *scalar;
          const auto [it, fresh] = f.keys.emplace(*scalar, m);
          if (!fresh)
            throw ConfigError(at_mark(file_, m), f.child_path, *scalar,
                              "each key once in a mapping (also given at " +
                                  at_mark(file_, it->second).str() + ")");
        }
        here = f.child_path;
      } else {
        f.next_is_key = true;
        here = f.child_path;
      }
    }
    if (path) *path = std::move(here);
    return start;
  }

  void end_node(YAML::anchor_t anchor, std::size_t start) {
    if (anchor != YAML::NullAnchor) anchor_sizes_[anchor] = nodes_ - start;
  }

  void open(const YAML::Mark& m, YAML::anchor_t anchor, bool is_map) {
    std::string path;
    const std::size_t start = begin_node(m, nullptr, &path);
    stack_.push_back(Frame{is_map, anchor, start, std::move(path), true, {}, 0, {}});
  }

  void close() {
    const Frame f = std::move(stack_.back());
    stack_.pop_back();
    end_node(f.anchor, f.start);
  }

  const std::string& file_;
  std::size_t nodes_ = 0;
  std::vector<Frame> stack_;
  std::map<YAML::anchor_t, std::size_t> anchor_sizes_;
};

YamlNode parse(const std::string& text, const std::string& name) {
  try {
    {
      std::istringstream in(text);
      YAML::Parser parser(in);
      DocumentScreen screen(name);
      parser.HandleNextDocument(screen);
    }
    return YamlNode(YAML::Load(text), name, "");
  } catch (const YAML::Exception& e) {
    throw ConfigError(at_mark(name, e.mark), "", "", "valid YAML (" + e.msg + ")");
  }
}

}  // namespace

std::string closest_key(const std::string& key, const std::vector<std::string>& known) {
  // Levenshtein distance, one row at a time.
  const auto distance = [](const std::string& a, const std::string& b) {
    std::vector<std::size_t> row(b.size() + 1);
    for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
    for (std::size_t i = 1; i <= a.size(); ++i) {
      std::size_t diag = row[0];
      row[0] = i;
      for (std::size_t j = 1; j <= b.size(); ++j) {
        const std::size_t up = row[j];
        row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
        diag = up;
      }
    }
    return row[b.size()];
  };
  constexpr std::size_t kMaxEdits = 2;  // one slip of the hand, or a swap
  std::string best;
  std::size_t best_d = kMaxEdits + 1;
  for (const auto& k : known) {
    const std::size_t d = distance(key, k);
    if (d < best_d && 2 * d < key.size()) {
      best = k;
      best_d = d;
    }
  }
  return best;
}

YamlNode YamlNode::load_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError({path, 0, 0}, "", "", "a readable file");
  // Read in chunks, stopping just past the limit: a huge file is refused unread.
  std::string text;
  char chunk[1 << 16];
  while (text.size() <= kMaxYamlBytes && in.read(chunk, sizeof chunk).gcount() > 0)
    text.append(chunk, static_cast<std::size_t>(in.gcount()));
  if (text.size() > kMaxYamlBytes)
    throw ConfigError({path, 0, 0}, "",
                      "a file of more than " + std::to_string(kMaxYamlBytes) + " bytes",
                      "a YAML file of at most " + std::to_string(kMaxYamlBytes) + " bytes");
  return parse(text, path);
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
      const std::string guess = closest_key(key, {allowed.begin(), allowed.end()});
      throw ConfigError(
          at_mark(file_, kv.first.Mark()), path_.empty() ? key : path_ + "." + key, key,
          "one of the keys: " + list + (guess.empty() ? "" : "; did you mean '" + guess + "'?"));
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
