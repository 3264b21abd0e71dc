#include "ypsrig/rig/config/csv.hpp"

#include <unistd.h>

#include <charconv>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <sstream>

namespace ypsrig::rig {

namespace {

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : line) {
    if (c == ',') {
      out.push_back(cur);
      cur.clear();
    } else if (c != '\r') {
      cur += c;
    }
  }
  out.push_back(cur);
  for (auto& s : out) {
    const auto b = s.find_first_not_of(" \t"), e = s.find_last_not_of(" \t");
    s = b == std::string::npos ? "" : s.substr(b, e - b + 1);
  }
  return out;
}

}  // namespace

CsvTable CsvTable::read_file(const std::string& path, const std::vector<std::string>& required) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError({path, 0, 0}, "", "", "a readable CSV file");
  std::stringstream ss;
  ss << in.rdbuf();
  return read_string(ss.str(), path, required);
}

CsvTable CsvTable::read_string(const std::string& text, const std::string& name,
                               const std::vector<std::string>& required) {
  CsvTable t;
  t.file_ = name;
  std::istringstream in(text);
  std::string line;
  int lineno = 0;
  bool have_header = false;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.find('\0') != std::string::npos)
      throw ConfigError({name, lineno, 0}, "", "binary data", "text CSV");
    if (line.empty() || line == "\r" || line[0] == '#') continue;
    auto cells = split(line);
    if (!have_header) {
      t.header_ = std::move(cells);
      have_header = true;
      for (const auto& r : required) {
        bool found = false;
        for (const auto& h : t.header_) found = found || h == r;
        if (!found) {
          std::string all;
          for (const auto& q : required) all += (all.empty() ? "" : ",") + q;
          throw ConfigError({name, lineno, 0}, r, line, "a header row with the columns " + all);
        }
      }
      continue;
    }
    if (cells.size() < t.header_.size()) cells.resize(t.header_.size());
    t.rows_.push_back(std::move(cells));
    t.lines_.push_back(lineno);
  }
  if (!have_header) throw ConfigError({name, 0, 0}, "", "an empty file", "a header row");
  return t;
}

bool CsvTable::has_column(const std::string& name) const {
  for (const auto& h : header_)
    if (h == name) return true;
  return false;
}

std::size_t CsvTable::index_of(const std::string& column) const {
  for (std::size_t i = 0; i < header_.size(); ++i)
    if (header_[i] == column) return i;
  throw ConfigError({file_, 1, 0}, column, "", "a column named '" + column + "'");
}

const std::string& CsvTable::text(std::size_t row, const std::string& column) const {
  return rows_.at(row).at(index_of(column));
}

void CsvTable::fail(std::size_t row, const std::string& column, const std::string& expected) const {
  const auto col = index_of(column);
  throw ConfigError({file_, lines_.at(row), static_cast<int>(col) + 1}, column,
                    rows_.at(row).at(col), expected);
}

double CsvTable::number(std::size_t row, const std::string& column, bool allow_missing) const {
  const std::string& s = text(row, column);
  if (allow_missing && (s.empty() || s == "nan" || s == "NaN" || s == "NAN")) return std::nan("");
  double v = 0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || ec != std::errc() || ptr != s.data() + s.size() || !std::isfinite(v))
    fail(row, column, allow_missing ? "a number, 'nan' or an empty cell" : "a finite number");
  return v;
}

long long CsvTable::integer(std::size_t row, const std::string& column) const {
  const std::string& s = text(row, column);
  long long v = 0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || ec != std::errc() || ptr != s.data() + s.size()) fail(row, column, "an integer");
  return v;
}

AtomicOutput::AtomicOutput(std::string path) : path_(std::move(path)) {
  if (path_ == "-") return;
  tmp_ = path_ + ".tmp." + std::to_string(::getpid());
  file_.open(tmp_, std::ios::binary | std::ios::trunc);
  if (!file_) throw ConfigError({path_, 0, 0}, "", "", "a writable output path");
}

AtomicOutput::~AtomicOutput() {
  if (!committed_ && !tmp_.empty()) {
    file_.close();
    std::remove(tmp_.c_str());
  }
}

std::ostream& AtomicOutput::stream() {
  return path_ == "-" ? std::cout : file_;
}

void AtomicOutput::commit() {
  if (path_ == "-") {
    std::cout.flush();
    committed_ = true;
    return;
  }
  file_.flush();
  const bool ok = static_cast<bool>(file_);
  file_.close();
  if (!ok || std::rename(tmp_.c_str(), path_.c_str()) != 0) {
    std::remove(tmp_.c_str());
    throw ConfigError({path_, 0, 0}, "", "", "a writable output path (write failed)");
  }
  committed_ = true;
}

std::string csv_number(double v) {
  if (!std::isfinite(v)) return "nan";
  char buf[64];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, v);
  return ec == std::errc() ? std::string(buf, ptr) : "nan";
}

}  // namespace ypsrig::rig
