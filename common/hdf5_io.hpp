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
///
/// Integrity: commit() appends a trailer after the HDF5 image, `SHKD-FNV` and the 16 hex
/// digits of the image's FNV-1a 64 digest (common/digest.hpp); HDF5 and h5py ignore bytes
/// after the image. H5Reader checks the digest of a file that carries one before HDF5 reads
/// a byte of it, so a file changed after it was written (a flipped byte, an edit in place) is
/// refused as damaged instead of being read wrongly or crashing the HDF5 library. A file
/// without the trailer (written by another program, or cut short) is read unchecked.

#include <cstdint>
#include <string>
#include <variant>
#include <vector>

#include "common/table.hpp"

namespace shakedown::io {

/// Files written under their `<path>.partial` names and renamed into place together by
/// publish(), so that a result of several files (a run file and its CSV tables) appears
/// whole or not at all: a write that fails leaves none of them under its final name.
class PendingFiles {
 public:
  PendingFiles() = default;
  /// Removes every `.partial` that was not published.
  ~PendingFiles();
  PendingFiles(const PendingFiles&) = delete;
  PendingFiles& operator=(const PendingFiles&) = delete;

  /// `<path>.partial` is written and complete; publish() renames it to `path`.
  void add(const std::string& path);
  /// Renames every added file into place, in the order added. Throws Error naming the file
  /// if a rename fails (then the files not yet renamed are removed by the destructor).
  void publish();
  [[nodiscard]] const std::vector<std::string>& paths() const noexcept { return paths_; }

 private:
  std::vector<std::string> paths_;
  std::size_t published_ = 0;
};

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

  /// Writes the file (with its digest trailer) to `<path>.partial` and renames it to
  /// `<path>` (replacing an old file). On a failure throws Error, removes the `.partial` and
  /// leaves `<path>` as it was. With `pending`, the complete `.partial` is handed to it and
  /// renamed by its publish() instead.
  void commit(PendingFiles* pending = nullptr);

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
  /// Opens `path`; throws Error if it is missing, not HDF5, or carries a digest trailer
  /// that does not match its content ("the file is damaged").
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
  /// True if the file carries a digest trailer (which then matched its content).
  [[nodiscard]] bool has_digest() const noexcept { return has_digest_; }

 private:
  struct Impl;
  Impl* impl_;
  std::string path_;
  bool has_digest_ = false;
};

/// Writes `table` as CSV: a header row `name [unit]`, then one row per table row, numbers
/// with 17 significant digits. Written to `<path>.partial` and renamed, like H5Writer (by
/// `pending` if given); a failed write removes the `.partial`.
void write_csv(const std::string& path, const Table& table, PendingFiles* pending = nullptr);

/// Writes `text` to `path` as it is, atomically like write_csv (`<path>.partial`, renamed);
/// a failed write throws Error naming the file and the reason and removes the `.partial`.
void write_text_file(const std::string& path, const std::string& text,
                     PendingFiles* pending = nullptr);

/// True if `path` reads as one of this program's result files (a DEM or model run) that
/// holds a finished result: /meta complete = 1, or collapsed = 1 (a collapse is a result).
/// False for anything else (missing, unreadable, damaged, incomplete).
bool holds_finished_result(const std::string& path);

}  // namespace shakedown::io
