#include "ypsrig/rig/config/config_error.hpp"

namespace ypsrig::rig {

std::string SourceLocation::str() const {
  std::string s = file.empty() ? "<input>" : file;
  if (line > 0) s += ":" + std::to_string(line);
  if (column > 0) s += ":" + std::to_string(column);
  return s;
}

namespace {
std::string compose(const SourceLocation& where, const std::string& key, const std::string& value,
                    const std::string& expected) {
  std::string s = where.str() + ": ";
  if (!key.empty()) s += "'" + key + "': ";
  if (!value.empty()) s += "got '" + value + "', ";
  s += "expected " + expected;
  return s;
}
}  // namespace

ConfigError::ConfigError(SourceLocation where, std::string key, std::string value,
                         std::string expected)
    : std::runtime_error(compose(where, key, value, expected)),
      where_(std::move(where)),
      key_(std::move(key)),
      value_(std::move(value)),
      expected_(std::move(expected)) {}

}  // namespace ypsrig::rig
