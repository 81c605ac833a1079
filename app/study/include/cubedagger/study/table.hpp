#pragma once
// CSV tables (header row + data rows, comma separated, no quoting needed for our values) and
// small file-system helpers: atomic text files and atomic result directories.

#include <filesystem>
#include <string>
#include <vector>

namespace cubedagger::study {

/// A CSV table held as strings; numeric access checks every cell and names file, row and column.
class Table {
 public:
  Table() = default;
  explicit Table(std::vector<std::string> header) : header_(std::move(header)) {}

  const std::vector<std::string>& header() const { return header_; }
  std::size_t rows() const { return rows_.size(); }
  void add_row(std::vector<std::string> row);
  const std::string& cell(std::size_t row, const std::string& column) const;
  double number(std::size_t row, const std::string& column) const;
  std::vector<double> column(const std::string& name) const;
  bool has_column(const std::string& name) const;

  std::string to_csv() const;
  /// Read a CSV file. Throws std::runtime_error naming the file and the line for unreadable files,
  /// rows of the wrong width and (with `required`) missing columns.
  static Table read(const std::filesystem::path& file,
                    const std::vector<std::string>& required = {});

  std::string origin;  ///< file it was read from (for messages)

 private:
  std::size_t index(const std::string& column) const;
  std::vector<std::string> header_;
  std::vector<std::vector<std::string>> rows_;
};

/// Format a double with enough digits to read it back (%.9g).
std::string fmt(double v);

/// Write a file atomically: temporary file in the same folder, flush, rename.
void write_text_atomic(const std::filesystem::path& file, const std::string& text);
std::string read_text(const std::filesystem::path& file);

}  // namespace cubedagger::study
