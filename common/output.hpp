#pragma once
/// @file
/// Guards for the program's outputs, used before and around the work that fills them:
///
/// - StagedFolder: a folder of results (a report) is written under `<folder>.partial` and
///   moved into place in one step by commit(), so a failure never leaves truncated files
///   under the final names and never destroys an earlier folder of the same name.
///
/// Single files are made atomic by their writers (io::H5Writer, io::write_csv): written to
/// `<path>.partial` and renamed.

#include <string>

namespace shakedown::io {

/// A results folder written under a temporary name and moved into place by commit().
class StagedFolder {
 public:
  /// Creates `<folder>.partial` empty (a stale one from a killed run is removed first).
  /// Throws Error if it cannot be created.
  explicit StagedFolder(std::string folder);
  /// Without commit(): removes the staging folder unless keep_on_failure() was called.
  ~StagedFolder();
  StagedFolder(const StagedFolder&) = delete;
  StagedFolder& operator=(const StagedFolder&) = delete;

  /// Where to write: `<folder>.partial`.
  [[nodiscard]] const std::string& staging() const noexcept { return staging_; }
  /// The final name.
  [[nodiscard]] const std::string& folder() const noexcept { return folder_; }

  /// Replaces `folder` by the staging folder: an atomic exchange (renameat2
  /// RENAME_EXCHANGE) when `folder` exists, then the old contents are removed; a rename
  /// otherwise. Throws Error if `folder` exists and is not a folder.
  void commit();
  /// A failure leaves the staging folder (with work worth keeping, e.g. DEM runs) in place.
  void keep_on_failure() noexcept { keep_ = true; }

 private:
  std::string folder_;
  std::string staging_;
  bool committed_ = false;
  bool keep_ = false;
};

}  // namespace shakedown::io
