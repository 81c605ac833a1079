#include "cubedagger/study/table.hpp"

#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "cubedagger/file_io.hpp"
#include "cubedagger/options/options.hpp"

namespace cubedagger::study {

using options::parse_double;

namespace fs = std::filesystem;

namespace {
std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (true) {
    auto comma = line.find(',', start);
    if (comma == std::string::npos) {
      out.push_back(line.substr(start));
      break;
    }
    out.push_back(line.substr(start, comma - start));
    start = comma + 1;
  }
  return out;
}
}  // namespace

void Table::add_row(std::vector<std::string> row) {
  if (row.size() != header_.size()) {
    throw std::logic_error("Table::add_row: row width " + std::to_string(row.size()) +
                           " != header width " + std::to_string(header_.size()));
  }
  rows_.push_back(std::move(row));
}

bool Table::has_column(const std::string& name) const {
  for (const auto& h : header_) {
    if (h == name) return true;
  }
  return false;
}

std::size_t Table::index(const std::string& column) const {
  for (std::size_t i = 0; i < header_.size(); ++i) {
    if (header_[i] == column) return i;
  }
  throw std::runtime_error((origin.empty() ? std::string("table") : origin) + ": no column '" +
                           column + "'");
}

const std::string& Table::cell(std::size_t row, const std::string& column) const {
  return rows_.at(row).at(index(column));
}

double Table::number(std::size_t row, const std::string& column) const {
  const std::string& text = cell(row, column);
  double v = 0;
  if (!parse_double(text, v)) {
    throw std::runtime_error((origin.empty() ? std::string("table") : origin) + ": data row " +
                             std::to_string(row + 1) + ", column '" + column +
                             "': not a number: '" + text + "'");
  }
  return v;
}

std::vector<double> Table::column(const std::string& name) const {
  std::vector<double> out;
  out.reserve(rows_.size());
  for (std::size_t r = 0; r < rows_.size(); ++r) out.push_back(number(r, name));
  return out;
}

std::string Table::to_csv() const {
  std::ostringstream o;
  auto write_row = [&](const std::vector<std::string>& row) {
    for (std::size_t i = 0; i < row.size(); ++i) o << (i ? "," : "") << row[i];
    o << "\n";
  };
  write_row(header_);
  for (const auto& r : rows_) write_row(r);
  return o.str();
}

Table Table::read(const fs::path& file, const std::vector<std::string>& required) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error(file.string() + ": cannot open for reading");
  Table t;
  t.origin = file.string();
  std::string line;
  std::size_t line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    auto cells = split_csv_line(line);
    if (t.header_.empty()) {
      t.header_ = cells;
      continue;
    }
    if (cells.size() != t.header_.size()) {
      throw std::runtime_error(file.string() + ":" + std::to_string(line_no) + ": " +
                               std::to_string(cells.size()) + " fields, expected " +
                               std::to_string(t.header_.size()) +
                               " (truncated or not a file written by cubedagger?)");
    }
    t.rows_.push_back(std::move(cells));
  }
  if (t.header_.empty()) throw std::runtime_error(file.string() + ": empty file, no CSV header");
  for (const auto& r : required) {
    if (!t.has_column(r)) {
      throw std::runtime_error(file.string() + ": missing column '" + r +
                               "' (not a file written by cubedagger?)");
    }
  }
  return t;
}

std::string fmt(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

void write_text_atomic(const fs::path& file, const std::string& text) {
  // Temporary file, fsync, rename; a full, read-only or failing disk is named with its fix.
  write_file_atomic(file.string(), text.data(), text.size(), "file");
}

std::string read_text(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error(file.string() + ": cannot open for reading");
  std::ostringstream o;
  o << in.rdbuf();
  return o.str();
}

}  // namespace cubedagger::study
