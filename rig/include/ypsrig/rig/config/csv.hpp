// CSV input and atomic file output for the command line's CSV contracts
// (DESIGN.md): header row required, extra columns ignored, `nan` or an empty
// cell means "not seen". CsvTable is the one reader of every CSV ypsrig reads
// (pose plans, LEDs, points, observations), so all of them follow one rule:
// a UTF-8 byte-order mark is stripped; lines starting with '#' and empty lines
// are skipped; a column name given twice is refused; every row has exactly as
// many cells as the header; a cell may be quoted ("a,b", "say ""hi""") but does
// not span lines; at most `max_rows` data rows and kMaxCsvLineBytes per line.
//
// Errors: ConfigError naming the file, the line (1-based, header = 1) and the
// column name, the value and what was expected.
#pragma once

#include <fstream>
#include <string>
#include <vector>

#include "ypsrig/rig/config/config_error.hpp"

namespace ypsrig::rig {

inline constexpr std::size_t kMaxCsvRows = 1'000'000;
inline constexpr std::size_t kMaxCsvLineBytes = 64u << 10;

class CsvTable {
 public:
  // Reads the whole file; every column in `required` must be in the header.
  // More than max_rows data rows is an error raised before they are all read.
  static CsvTable read_file(const std::string& path, const std::vector<std::string>& required,
                            std::size_t max_rows = kMaxCsvRows);
  static CsvTable read_string(const std::string& text, const std::string& name,
                              const std::vector<std::string>& required,
                              std::size_t max_rows = kMaxCsvRows);

  std::size_t rows() const { return rows_.size(); }
  const std::string& file() const { return file_; }
  int line_of(std::size_t row) const { return lines_.at(row); }
  bool has_column(const std::string& name) const;
  const std::string& text(std::size_t row, const std::string& column) const;
  // A finite number, or NaN for `nan` / empty when allow_missing.
  double number(std::size_t row, const std::string& column, bool allow_missing = false) const;
  long long integer(std::size_t row, const std::string& column) const;
  [[noreturn]] void fail(std::size_t row, const std::string& column,
                         const std::string& expected) const;

 private:
  static CsvTable read_stream(std::istream& in, const std::string& name,
                              const std::vector<std::string>& required, std::size_t max_rows);
  std::size_t index_of(const std::string& column) const;
  std::string file_;
  int header_line_ = 1;
  std::vector<std::string> header_;
  std::vector<std::vector<std::string>> rows_;
  std::vector<int> lines_;
};

// An LED table: the header led,X,Y,Z (mm) plus any optional columns; a file
// whose LED column is named `id` is refused with a message that says so.
CsvTable read_led_csv(const std::string& path);

// Writes to a temporary file beside `path` and renames it into place on
// commit(), so a failed command never leaves a half-written output behind.
// The destructor removes the temporary if commit() was not reached.
// path "-" writes straight to standard output.
class AtomicOutput {
 public:
  explicit AtomicOutput(std::string path);
  ~AtomicOutput();
  AtomicOutput(const AtomicOutput&) = delete;
  AtomicOutput& operator=(const AtomicOutput&) = delete;
  std::ostream& stream();
  void commit();  // throws ConfigError when the file cannot be written

 private:
  std::string path_, tmp_;
  std::ofstream file_;
  bool committed_ = false;
};

// Formats a double for CSV: "nan" for non-finite, else shortest round-trip text.
std::string csv_number(double v);

}  // namespace ypsrig::rig
