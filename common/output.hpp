#pragma once
/// @file
/// Guards for the program's outputs, used before and around the work that fills them, so
/// that nothing of the user's is ever deleted:
///
/// - OutputPlan: every name a command will write (its files, their `.partial` and `.lock`
///   names, CSV tables, checkpoints, report folders and their staging names) is collected in
///   one place, checked against every input by file identity (device and inode, so any
///   spelling, link or relative path is seen through) and locked, before any work;
/// - check_output_file(): an output file's folder exists and is writable and the output is
///   not a folder, checked before any work (a bad `-o` fails in a second, not after the run);
/// - OutputLock: one writer per output at a time. A second program writing the same output
///   is refused with a message naming the output, instead of both writing one `.partial`;
/// - StagedFolder: a folder of results (a report) is written under `<folder>.partial` and
///   moved into place in one step by commit(), so a failure never leaves truncated files
///   under the final names and never destroys an earlier folder of the same name. Every
///   report folder holds a marker file (kReportMarker) naming its kind and whether it is
///   complete; a report replaces only an empty folder or a report of its own kind, and a
///   report that is not complete never replaces a complete one (it goes to
///   `<folder>.incomplete`).
///
/// Single files are made atomic by their writers (io::H5Writer, io::write_csv): written to
/// `<path>.partial` and renamed. A result that is not complete never replaces a finished
/// one either: result_path() names where it goes.

#include <memory>
#include <string>
#include <vector>

namespace shakedown::io {

/// The marker file inside every report folder (StagedFolder): its kind and state, as TOML.
inline constexpr const char* kReportMarker = ".shakedown-report";

/// Throws Error (bad input, exit 2) unless `path` can be written as a file: its folder
/// exists, is a folder and is writable, and `path` is not an existing folder. `option`
/// names where the path came from in the message (e.g. "-o").
void check_output_file(const std::string& path, const std::string& option = "-o");

/// `path` without trailing slashes ("dir/" → "dir"; "/" stays "/").
std::string without_trailing_slash(std::string path);

/// Makes the parent folders of output folder `folder` and refuses (Error, exit 2) an `-o`
/// that is an existing file; before any work. The folder's names are then claimed with an
/// OutputPlan.
void prepare_output_folder(const std::string& folder);

/// Where a result of `path` that is not complete goes when `path` holds a finished result:
/// "run.h5" → "run.incomplete.h5", "table.csv" → "table.incomplete.csv".
std::string incomplete_path(const std::string& path);

/// The name a result is written under: `path`, or incomplete_path(path) when the result is
/// not `finished` and `path` holds a finished result (io::holds_finished_result), which is
/// then kept.
std::string result_path(const std::string& path, bool finished);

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

/// Every name a command will write, and every file it reads; claim() checks them against
/// each other and takes the locks, before any work. A command declares:
///   input(): what it reads (scene, model, path table, run files, a packing …);
///   file(): a file it writes atomically (with its `.partial`, and `.lock` when locked);
///   folder(): a folder it writes files into (a sweep), locked as a whole;
///   report_folder(): a folder of a kind it replaces as a whole (StagedFolder, which locks
///     it), with its `.partial`, `.incomplete` and `.old` names.
/// claim() refuses (Error, exit 2, nothing written) an output name that ends in `.partial` or
/// `.lock` (the program's own temporary names), an output that is an input (however spelt),
/// a replaced folder that holds an input or the working folder, and a replaced folder name
/// that holds anything but an empty folder or a report of its kind; then locks.
class OutputPlan {
 public:
  OutputPlan();
  ~OutputPlan();
  OutputPlan(const OutputPlan&) = delete;
  OutputPlan& operator=(const OutputPlan&) = delete;

  /// A file or folder the command reads (empty: ignored).
  void input(const std::string& path);
  /// A file the command writes under `path` (via `path.partial`); `lock`: claim() locks it.
  void file(const std::string& path, bool lock = true);
  /// A folder the command writes files into; claim() locks it.
  void folder(const std::string& path);
  /// A report folder of `kind` replaced as a whole by a StagedFolder (which takes its lock).
  void report_folder(const std::string& path, const std::string& kind);

  /// Checks and locks; see the class comment. `option` names where the outputs came from.
  void claim(const std::string& option = "-o");

  /// Every output name declared so far, derived names included (for messages and tests).
  [[nodiscard]] std::vector<std::string> output_names() const;

 private:
  struct Output {
    std::string path;
    bool named = true;  ///< a name the user gave or a result name (not a temporary)
    bool lock = false;
    bool replaced_folder = false;  ///< removed or swapped as a whole
    std::string kind;              ///< of a report folder: what it may replace
  };
  void add(Output output);
  std::vector<std::string> inputs_;
  std::vector<Output> outputs_;
  std::vector<std::unique_ptr<OutputLock>> locks_;
};

/// A results folder of a kind (a report of `fit`, `compare`, `demo`, `model accuracy`, a
/// ParaView folder), written under a temporary name and moved into place by commit(). It
/// holds an OutputLock on the folder from construction to destruction (two stagings of one
/// folder would share a name).
class StagedFolder {
 public:
  /// Locks the folder (OutputLock) and checks what its names hold: `folder` must be missing,
  /// an empty folder or a report of `kind` (its marker); `<folder>.partial`,
  /// `<folder>.incomplete` and `<folder>.old` missing or of `kind` too. Then creates the
  /// parent folders if missing and `<folder>.partial` with a marker of `kind` (a stale one
  /// of this kind, left by a killed run, is removed first). Throws Error (exit 2) before any
  /// work if another program writes the folder, if a name holds anything else (it is left
  /// alone), or if it cannot be created.
  StagedFolder(std::string folder, std::string kind);
  /// Without commit(): removes the staging folder unless keep_on_failure() was called.
  ~StagedFolder();
  StagedFolder(const StagedFolder&) = delete;
  StagedFolder& operator=(const StagedFolder&) = delete;

  /// Where to write: `<folder>.partial`.
  [[nodiscard]] const std::string& staging() const noexcept { return staging_; }
  /// The final name.
  [[nodiscard]] const std::string& folder() const noexcept { return folder_; }
  [[nodiscard]] const std::string& kind() const noexcept { return kind_; }

  /// Where commit(complete) will move the staging folder: `folder`, or
  /// `<folder>.incomplete` when the result is not complete and `folder` holds a complete
  /// report, which is kept.
  [[nodiscard]] std::string destination(bool complete) const;

  /// Marks the staging folder complete or not and moves it to destination(complete): an
  /// atomic exchange (renameat2 RENAME_EXCHANGE) with an existing folder, whose old contents
  /// are then removed, or a rename. Returns the folder written. Throws Error if the
  /// destination changed since construction into something that is not a report of this
  /// kind.
  std::string commit(bool complete = true);
  /// A failure leaves the staging folder (with work worth keeping, e.g. DEM runs) in place.
  void keep_on_failure() noexcept { keep_ = true; }

 private:
  std::string folder_;
  std::string staging_;
  std::string kind_;
  std::unique_ptr<OutputLock> lock_;
  bool committed_ = false;
  bool keep_ = false;
};

}  // namespace shakedown::io
