#pragma once
/// @file
/// A column table with units: the in-memory form of every time history and per-cycle
/// table the toolkit writes. Each column has a name (snake_case, the dataset name in
/// HDF5 and the header in CSV), a unit string and a one-line description that states
/// the sign convention where it matters. Values are doubles; counts are stored exactly.

#include <cstddef>
#include <string>
#include <vector>

namespace shakedown {

/// One named column of a Table.
struct Column {
  std::string name;         ///< dataset / CSV header name, e.g. "gamma"
  std::string unit;         ///< e.g. "1", "k_n", "Pa", "t_s", "s"
  std::string description;  ///< meaning and sign convention
  std::vector<double> values;
};

/// A set of equally long columns. Rows are appended whole with append_row().
class Table {
 public:
  Table() = default;
  explicit Table(std::string name, std::string description = {})
      : name_(std::move(name)), description_(std::move(description)) {}

  /// Adds an empty column; must be called before the first append_row(). Returns its index.
  std::size_t add_column(std::string name, std::string unit, std::string description);

  /// Appends one value per column, in column order. Throws Error on a size mismatch.
  void append_row(const std::vector<double>& row);

  /// Index of the column called `name`; throws Error naming the table if there is none.
  [[nodiscard]] std::size_t index_of(const std::string& name) const;
  [[nodiscard]] bool has_column(const std::string& name) const;
  [[nodiscard]] const Column& column(const std::string& name) const {
    return columns_[index_of(name)];
  }
  [[nodiscard]] const std::vector<double>& values(const std::string& name) const {
    return column(name).values;
  }

  [[nodiscard]] const std::string& name() const noexcept { return name_; }
  [[nodiscard]] const std::string& description() const noexcept { return description_; }
  [[nodiscard]] const std::vector<Column>& columns() const noexcept { return columns_; }
  [[nodiscard]] std::vector<Column>& columns() noexcept { return columns_; }
  [[nodiscard]] std::size_t rows() const noexcept {
    return columns_.empty() ? 0 : columns_.front().values.size();
  }

 private:
  std::string name_;
  std::string description_;
  std::vector<Column> columns_;
};

}  // namespace shakedown
