// ConfigError — the one exception for bad input files (YAML or CSV).
//
// It crosses the boundary where a run must stop before it starts: the command
// line catches it, prints what() and exits 2. The message names the file, the
// line and column (1-based), the key or column, the value and what was expected.
#pragma once

#include <stdexcept>
#include <string>

namespace ypsrig::rig {

struct SourceLocation {
  std::string file;
  int line = 0;    // 1-based; 0 = unknown
  int column = 0;  // 1-based; 0 = unknown
  std::string str() const;
};

class ConfigError : public std::runtime_error {
 public:
  ConfigError(SourceLocation where, std::string key, std::string value, std::string expected);
  const SourceLocation& where() const { return where_; }
  const std::string& key() const { return key_; }
  const std::string& value() const { return value_; }
  const std::string& expected() const { return expected_; }

 private:
  SourceLocation where_;
  std::string key_, value_, expected_;
};

}  // namespace ypsrig::rig
