#pragma once
/// @file
/// Guards for the program's outputs, used before and around the work that fills them:
///
/// - check_output_file(): an output file's folder exists and is writable and the output is
///   not a folder, checked before any work (a bad `-o` fails in a second, not after the run);
/// - OutputLock: one writer per output at a time. A second program writing the same output
///   is refused with a message naming the output, instead of both writing one `.partial`;
/// - StagedFolder: a folder of results (a report) is written under `<folder>.partial` and
///   moved into place in one step by commit(), so a failure never leaves truncated files
///   under the final names and never destroys an earlier folder of the same name.
///
/// Single files are made atomic by their writers (io::H5Writer, io::write_csv): written to
/// `<path>.partial` and renamed.

#include <memory>
#include <string>

namespace shakedown::io {

/// Throws Error (bad input, exit 2) unless `path` can be written as a file: its folder
/// exists, is a folder and is writable, and `path` is not an existing folder. `option`
/// names where the path came from in the message (e.g. "-o").
void check_output_file(const std::string& path, const std::string& option = "-o");

/// An exclusive advisory lock (flock) on `<output>.lock`, held for the object's lifetime;
/// the lock file holds the holder's process id and is removed on release. A lock is held
/// by an open file, so it also excludes a second writer inside the same process, and the
/// kernel drops it when the program dies (a lock file left by a killed run does not block
/// the next one).
class OutputLock {
 public:
  /// Takes the lock without waiting. Throws Error naming `output` (and the holder's process
  /// id) if another writer holds it, or if the lock file cannot be created (the folder is
  /// missing or read-only).
  explicit OutputLock(const std::string& output);
  ~OutputLock();
  OutputLock(const OutputLock&) = delete;
  OutputLock& operator=(const OutputLock&) = delete;

  [[nodiscard]] const std::string& lock_path() const noexcept { return lock_path_; }

 private:
  std::string lock_path_;
  int fd_ = -1;
};

/// A results folder written under a temporary name and moved into place by commit(). It
/// holds an OutputLock on the folder from construction to destruction (two stagings of one
/// folder would share a name).
class StagedFolder {
 public:
  /// Creates the folder's parent folders if missing, locks the folder (OutputLock), and
  /// creates `<folder>.partial` empty (a stale one from a killed run is removed first).
  /// Throws Error if another program writes the folder or if it cannot be created.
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
  std::unique_ptr<OutputLock> lock_;
  bool committed_ = false;
  bool keep_ = false;
};

}  // namespace shakedown::io
