#include "ypsrig/rig/config/csv.hpp"

#include <unistd.h>

#include <charconv>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <iterator>
#include <sstream>
#include <string_view>

namespace ypsrig::rig {

namespace {

constexpr std::string_view kUtf8Bom = "\xEF\xBB\xBF";

std::string trimmed(const std::string& s) {
  const auto b = s.find_first_not_of(" \t"), e = s.find_last_not_of(" \t");
  return b == std::string::npos ? "" : s.substr(b, e - b + 1);
}

// Cells of one line; a cell may be quoted ("a,b", "say ""hi""") as spreadsheets
// and our own writers quote them. Spaces around a cell are not part of it.
std::vector<std::string> split(const std::string& line, const std::string& name, int lineno) {
  std::vector<std::string> out;
  std::string cur;
  bool quoted = false, was_quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c != '"') {
        cur += c;
      } else if (i + 1 < line.size() && line[i + 1] == '"') {
        cur += '"';
        ++i;
      } else {
        quoted = false;
      }
    } else if (c == '"' && trimmed(cur).empty() && !was_quoted) {
      cur.clear();
      quoted = was_quoted = true;
    } else if (c == ',') {
      out.push_back(was_quoted ? cur : trimmed(cur));
      cur.clear();
      was_quoted = false;
    } else if (was_quoted && c != ' ' && c != '\t') {
      throw ConfigError({name, lineno, static_cast<int>(out.size()) + 1}, "", line,
                        "a quoted cell followed by ',' or the end of the line");
    } else if (!was_quoted) {
      cur += c;
    }
  }
  if (quoted)
    throw ConfigError({name, lineno, static_cast<int>(out.size()) + 1}, "", line,
                      "a closing '\"' on the same line (quoted cells do not span lines)");
  out.push_back(was_quoted ? cur : trimmed(cur));
  return out;
}

// One line without its end (\n or \r\n); false at the end of the input.
bool next_line(std::istream& in, std::string& line, const std::string& name, int lineno) {
  line.clear();
  std::istreambuf_iterator<char> it(in), end;
  if (it == end) return false;
  for (; it != end; ++it) {
    const char c = *it;
    if (c == '\n') {
      ++it;
      break;
    }
    if (line.size() >= kMaxCsvLineBytes)
      throw ConfigError({name, lineno, 0}, "",
                        "a line of more than " + std::to_string(kMaxCsvLineBytes) + " bytes",
                        "CSV lines of at most " + std::to_string(kMaxCsvLineBytes) + " bytes");
    line += c;
  }
  if (!line.empty() && line.back() == '\r') line.pop_back();
  return true;
}

}  // namespace

CsvTable CsvTable::read_file(const std::string& path, const std::vector<std::string>& required,
                             std::size_t max_rows) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError({path, 0, 0}, "", "", "a readable CSV file");
  return read_stream(in, path, required, max_rows);
}

CsvTable CsvTable::read_string(const std::string& text, const std::string& name,
                               const std::vector<std::string>& required, std::size_t max_rows) {
  std::istringstream in(text);
  return read_stream(in, name, required, max_rows);
}

CsvTable CsvTable::read_stream(std::istream& in, const std::string& name,
                               const std::vector<std::string>& required, std::size_t max_rows) {
  CsvTable t;
  t.file_ = name;
  std::string line;
  int lineno = 0;
  bool have_header = false;
  while (next_line(in, line, name, lineno + 1)) {
    ++lineno;
    // A spreadsheet's UTF-8 byte-order mark is not part of the first column's name.
    if (lineno == 1 && line.starts_with(kUtf8Bom)) line.erase(0, kUtf8Bom.size());
    if (line.find('\0') != std::string::npos)
      throw ConfigError({name, lineno, 0}, "", "binary data", "text CSV");
    if (line.empty() || line[0] == '#') continue;
    auto cells = split(line, name, lineno);
    if (!have_header) {
      t.header_ = std::move(cells);
      have_header = true;
      for (std::size_t i = 0; i < t.header_.size(); ++i)
        for (std::size_t j = 0; j < i; ++j)
          if (t.header_[i] == t.header_[j])
            throw ConfigError(
                {name, lineno, static_cast<int>(i) + 1}, t.header_[i], line,
                "each column name once in the header (also column " + std::to_string(j + 1) + ")");
      for (const auto& r : required) {
        if (!t.has_column(r)) {
          std::string all;
          for (const auto& q : required) all += (all.empty() ? "" : ",") + q;
          throw ConfigError({name, lineno, 0}, r, line, "a header row with the columns " + all);
        }
      }
      t.header_line_ = lineno;
      continue;
    }
    if (cells.size() != t.header_.size())
      throw ConfigError({name, lineno, 0}, "", std::to_string(cells.size()) + " cells",
                        std::to_string(t.header_.size()) +
                            " cells, one per column of the header (line " +
                            std::to_string(t.header_line_) + ")");
    if (t.rows_.size() >= max_rows)
      throw ConfigError({name, lineno, 0}, "", "more than " + std::to_string(max_rows) + " rows",
                        "at most " + std::to_string(max_rows) + " data rows");
    t.rows_.push_back(std::move(cells));
    t.lines_.push_back(lineno);
  }
  if (in.bad()) throw ConfigError({name, lineno, 0}, "", "", "a readable CSV file (read error)");
  if (!have_header) throw ConfigError({name, 0, 0}, "", "an empty file", "a header row");
  return t;
}

CsvTable read_led_csv(const std::string& path) {
  try {
    return CsvTable::read_file(path, {"led", "X", "Y", "Z"});
  } catch (const ConfigError& e) {
    // The one header with another name for the LED column: say which it is.
    if (e.key() != "led") throw;
    const CsvTable t = CsvTable::read_file(path, {});
    if (!t.has_column("id")) throw;
    throw ConfigError(e.where(), "id", "id",
                      "the LED header led,X,Y,Z (rename the column 'id' to 'led'; 'id' heads "
                      "the observations and reconstruct's output)");
  }
}

bool CsvTable::has_column(const std::string& name) const {
  for (const auto& h : header_)
    if (h == name) return true;
  return false;
}

std::size_t CsvTable::index_of(const std::string& column) const {
  for (std::size_t i = 0; i < header_.size(); ++i)
    if (header_[i] == column) return i;
  throw ConfigError({file_, header_line_, 0}, column, "", "a column named '" + column + "'");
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
