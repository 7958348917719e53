#pragma once
/// @file
/// HDF5 and CSV output of Tables, and the reading side used to restart from a prepared
/// packing and (later) by calibration. Files are laid out so h5py reads them without
/// knowledge of this code: a Table becomes a group with one 1-D float64 dataset per
/// column, each with string attributes `unit` and `description`; the group has
/// attributes `description` and `rows`.
///
/// Writing is atomic: the file is built in memory and commit() writes it to
/// `<path>.partial`, then renames that to `<path>`. A failed write (disk full, `ulimit -f`)
/// throws Error naming the file and the reason and removes the `.partial`; a writer
/// destroyed without commit() (an exception) removes it too. An earlier file at `<path>`
/// is replaced only by a complete one. Only a killed program leaves a `.partial`, whose
/// name says it is incomplete. Runs that stop on a numerical failure still commit, with
/// `/meta` attributes `complete = 0` and `status`.

#include <cstdint>
#include <string>
#include <variant>
#include <vector>

#include "common/table.hpp"

namespace shakedown::io {

/// An attribute value: text, a real number or an integer.
using AttributeValue = std::variant<std::string, double, std::int64_t>;

struct Attribute {
  std::string name;
  AttributeValue value;
};

/// Writes one HDF5 file atomically (see file comment). All HDF5 errors become
/// shakedown::Error naming the file and the object.
class H5Writer {
 public:
  /// Creates `<path>.partial` (truncating it). Throws Error if the folder is missing or not
  /// writable.
  explicit H5Writer(std::string path);
  ~H5Writer();
  H5Writer(const H5Writer&) = delete;
  H5Writer& operator=(const H5Writer&) = delete;

  /// Creates group `group` (e.g. "/history"; parents created as needed) and writes `table`.
  void write_table(const std::string& group, const Table& table);
  /// Creates the group if needed and sets attributes on it ("/" is the root).
  void write_attributes(const std::string& group, const std::vector<Attribute>& attributes);
  /// A scalar variable-length string dataset `group/name` (reads back as str in h5py).
  void write_text(const std::string& group, const std::string& name, const std::string& text,
                  const std::string& description = {});
  /// A float64 dataset of shape (rows, cols) (cols = 1 → 1-D) with `unit`/`description`.
  void write_array(const std::string& group, const std::string& name,
                   const std::vector<double>& row_major, std::size_t rows, std::size_t cols,
                   const std::string& unit, const std::string& description);
  /// An int64 1-D dataset (indices, counts).
  void write_indices(const std::string& group, const std::string& name,
                     const std::vector<std::int64_t>& values, const std::string& description);

  /// Writes the file to `<path>.partial` and renames it to `<path>` (replacing an old
  /// file). On a failure throws Error, removes the `.partial` and leaves `<path>` as it was.
  void commit();

  [[nodiscard]] const std::string& path() const noexcept { return path_; }

 private:
  struct Impl;
  Impl* impl_;
  std::string path_;
  bool committed_ = false;
};

/// Reads files written by H5Writer (or anything with the same layout). Errors name the
/// file and the missing or malformed object.
class H5Reader {
 public:
  explicit H5Reader(std::string path);
  ~H5Reader();
  H5Reader(const H5Reader&) = delete;
  H5Reader& operator=(const H5Reader&) = delete;

  [[nodiscard]] bool has(const std::string& object_path) const;
  /// True if the (existing) object carries an attribute called `name`.
  [[nodiscard]] bool has_attribute(const std::string& object, const std::string& name) const;
  [[nodiscard]] Table read_table(const std::string& group) const;
  [[nodiscard]] std::string read_text(const std::string& group, const std::string& name) const;
  /// Returns the data row-major; `rows`/`cols` receive the shape (cols = 1 for 1-D).
  [[nodiscard]] std::vector<double> read_array(const std::string& group, const std::string& name,
                                               std::size_t* rows = nullptr,
                                               std::size_t* cols = nullptr) const;
  [[nodiscard]] std::vector<std::int64_t> read_indices(const std::string& group,
                                                       const std::string& name) const;
  [[nodiscard]] std::string read_string_attribute(const std::string& object,
                                                  const std::string& name) const;
  [[nodiscard]] double read_double_attribute(const std::string& object,
                                             const std::string& name) const;
  [[nodiscard]] std::int64_t read_int_attribute(const std::string& object,
                                                const std::string& name) const;

  [[nodiscard]] const std::string& path() const noexcept { return path_; }

 private:
  struct Impl;
  Impl* impl_;
  std::string path_;
};

/// Writes `table` as CSV: a header row `name [unit]`, then one row per table row, numbers
/// with 17 significant digits. Written to `<path>.partial` and renamed, like H5Writer; a
/// failed write removes the `.partial`.
void write_csv(const std::string& path, const Table& table);

/// Writes `text` to `path` as it is, atomically like write_csv (`<path>.partial`, renamed);
/// a failed write throws Error naming the file and the reason and removes the `.partial`.
void write_text_file(const std::string& path, const std::string& text);

}  // namespace shakedown::io
