#include "common/output.hpp"

#include <fcntl.h>     // AT_FDCWD
#include <stdio.h>     // renameat2, RENAME_EXCHANGE (glibc ≥ 2.28)
#include <sys/file.h>  // flock
#include <sys/stat.h>  // stat
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <system_error>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "common/error.hpp"
#include "common/hdf5_io.hpp"

namespace shakedown::io {

namespace fs = std::filesystem;

namespace {

/// A file's identity: the same file has it under every name (links, spellings).
struct Identity {
  dev_t device = 0;
  ino_t inode = 0;
  bool operator==(const Identity&) const = default;
};

std::optional<Identity> identity_of(const std::string& path) {
  struct stat st {};
  if (path.empty() || ::stat(path.c_str(), &st) != 0) return std::nullopt;
  return Identity{st.st_dev, st.st_ino};
}

/// The folders that hold `path`, innermost first (its own parent up to the root).
std::vector<fs::path> holding_folders(const std::string& path) {
  std::error_code ec;
  fs::path p = fs::weakly_canonical(fs::absolute(path, ec), ec);
  std::vector<fs::path> folders;
  while (p.has_relative_path()) {
    p = p.parent_path();
    folders.push_back(p);
  }
  return folders;
}

struct Marker {
  std::string kind;
  std::string state;  ///< "staging", "complete" or "incomplete"
};

/// The marker of report folder `folder`, or nothing if it has none (or an unreadable one).
std::optional<Marker> read_marker(const fs::path& folder) {
  std::ifstream in(folder / kReportMarker);
  if (!in) return std::nullopt;
  std::stringstream text;
  text << in.rdbuf();
  try {
    const toml::table t = toml::parse(text.str());
    const auto kind = t["kind"].value<std::string>();
    const auto state = t["state"].value<std::string>();
    if (!kind || !state) return std::nullopt;
    return Marker{*kind, *state};
  } catch (const toml::parse_error&) {
    return std::nullopt;
  }
}

void write_marker(const fs::path& folder, const std::string& kind, const std::string& state) {
  write_text_file((folder / kReportMarker).string(),
                  fmt::format("# A shakedown report folder: shakedown replaces it only with a "
                              "report of the same kind.\nkind = \"{}\"\nstate = \"{}\"\n",
                              kind, state));
}

enum class FolderState { missing, empty, ours, ours_complete, other };

/// What `path` holds, for a report of `kind` that would replace it.
FolderState folder_state(const std::string& path, const std::string& kind) {
  std::error_code ec;
  const fs::file_status status = fs::symlink_status(path, ec);
  if (!fs::exists(status)) return FolderState::missing;
  if (!fs::is_directory(status)) return FolderState::other;  // a file, or a link to anything
  const std::optional<Marker> marker = read_marker(path);
  if (marker && marker->kind == kind)
    return marker->state == "complete" ? FolderState::ours_complete : FolderState::ours;
  if (fs::is_empty(path, ec) && !ec) return FolderState::empty;
  return FolderState::other;
}

/// Refuses `path` unless a report of `kind` may replace it; `role` says what the name is.
void require_replaceable(const std::string& path, const std::string& kind,
                         const std::string& role) {
  if (folder_state(path, kind) != FolderState::other) return;
  std::error_code ec;
  const fs::file_status status = fs::symlink_status(path, ec);
  if (fs::is_symlink(status))
    throw Error(
        fmt::format("{} {} is a symbolic link; a {} report replaces only a folder of its "
                    "own: give the folder itself or another -o",
                    role, path, kind));
  if (!fs::is_directory(status))
    throw Error(
        fmt::format("{} {} is an existing file, not a report folder; it is left alone: "
                    "give another -o",
                    role, path));
  throw Error(fmt::format(
      "{} {} is a folder that is not a shakedown {} report (it holds no {} naming one); a {} "
      "report replaces only an empty folder or a report of its kind, so {} is left alone: give "
      "another -o, or remove it yourself",
      role, path, kind, kReportMarker, kind, path));
}

/// Swaps `staging` into `target` in one step (renameat2 RENAME_EXCHANGE), or renames it
/// when `target` does not exist; the old contents, now under `staging`, are removed.
void move_into_place(const std::string& staging, const std::string& target,
                     const std::string& kind) {
  std::error_code ec;
  if (!fs::exists(fs::symlink_status(target, ec))) {
    fs::rename(staging, target, ec);
    if (ec)
      throw Error(fmt::format("cannot move {} to {}: {}; the results are in {}", staging, target,
                              ec.message(), staging));
    return;
  }
  // One step: readers see the old folder or the new one, never a mixture or nothing.
  if (renameat2(AT_FDCWD, staging.c_str(), AT_FDCWD, target.c_str(), RENAME_EXCHANGE) == 0) {
    fs::remove_all(staging, ec);  // now the old folder's contents
    return;
  }
  const int error = errno;
  // A file system without RENAME_EXCHANGE: move the old folder aside, then the new in.
  if (error != EINVAL && error != ENOSYS)
    throw Error(fmt::format("cannot move {} to {}: {}; the results are in {}", staging, target,
                            std::strerror(error), staging));
  const std::string old = target + ".old";
  require_replaceable(old, kind, fmt::format("the name that -o {} uses,", target));
  fs::remove_all(old, ec);
  fs::rename(target, old, ec);
  if (!ec) fs::rename(staging, target, ec);
  if (ec)
    throw Error(fmt::format("cannot move {} to {}: {}; the results are in {}", staging, target,
                            ec.message(), staging));
  fs::remove_all(old, ec);
}

}  // namespace

void prepare_output_folder(const std::string& folder) {
  std::error_code ec;
  const fs::path parent = fs::path(without_trailing_slash(folder)).parent_path();
  if (!parent.empty()) fs::create_directories(parent, ec);
  if (ec)
    throw Error(fmt::format("cannot create the folder {} (for {}): {}", parent.string(), folder,
                            ec.message()));
  if (fs::exists(folder, ec) && !fs::is_directory(folder, ec))
    throw Error(fmt::format("-o {} is an existing file, not a folder; give another -o", folder));
}

std::string without_trailing_slash(std::string path) {
  while (path.size() > 1 && path.back() == '/') path.pop_back();
  return path;
}

std::string incomplete_path(const std::string& path) {
  const fs::path p(path);
  return (p.parent_path() / (p.stem().string() + ".incomplete" + p.extension().string())).string();
}

std::string result_path(const std::string& path, bool finished) {
  if (finished || !holds_finished_result(path)) return path;
  return incomplete_path(path);
}

void check_output_file(const std::string& path, const std::string& option) {
  std::error_code ec;
  if (fs::is_directory(path, ec))
    throw Error(fmt::format("{} {} is a folder; give a file name (e.g. {})", option, path,
                            (fs::path(path) / "run.h5").string()));
  const fs::path parent =
      fs::path(path).parent_path().empty() ? fs::path(".") : fs::path(path).parent_path();
  if (!fs::exists(parent, ec))
    throw Error(fmt::format("{} {}: the folder {} does not exist; create it first", option, path,
                            parent.string()));
  if (!fs::is_directory(parent, ec))
    throw Error(fmt::format("{} {}: {} is not a folder", option, path, parent.string()));
  if (::access(parent.c_str(), W_OK | X_OK) != 0)
    throw Error(fmt::format("{} {}: the folder {} is not writable ({})", option, path,
                            parent.string(), std::strerror(errno)));
}

OutputLock::OutputLock(const std::string& output) : lock_path_(output + ".lock") {
  for (;;) {
    const int fd = ::open(lock_path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0666);
    if (fd < 0)
      throw Error(
          fmt::format("cannot create {} (the lock that keeps two programs from writing "
                      "{} at once): {}; does the folder exist and is it writable?",
                      lock_path_, output, std::strerror(errno)));
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int error = errno;
      char holder[32] = {};
      const ssize_t n = ::pread(fd, holder, sizeof holder - 1, 0);
      ::close(fd);
      if (error == EWOULDBLOCK) {
        const std::string pid = n > 0 ? std::string(holder, static_cast<std::size_t>(n)) : "";
        throw Error(
            fmt::format("{} is being written by another shakedown{} (it holds {}); "
                        "wait for it to finish or give another -o",
                        output, pid.empty() ? "" : " (process " + pid + ")", lock_path_));
      }
      throw Error(fmt::format("cannot lock {}: {}", lock_path_, std::strerror(error)));
    }
    // The holder before us removes the file on release: if it did so between our open and
    // our flock, we hold a lock on a file nobody else sees; take the new one instead.
    struct stat opened {};
    struct stat named {};
    if (::fstat(fd, &opened) == 0 && ::stat(lock_path_.c_str(), &named) == 0 &&
        opened.st_ino == named.st_ino && opened.st_dev == named.st_dev) {
      fd_ = fd;
      break;
    }
    ::close(fd);
  }
  const std::string pid = std::to_string(::getpid());
  if (::ftruncate(fd_, 0) == 0) {
    [[maybe_unused]] const ssize_t n = ::pwrite(fd_, pid.data(), pid.size(), 0);
  }
}

OutputLock::~OutputLock() {
  if (fd_ < 0) return;
  ::unlink(lock_path_.c_str());  // before closing: nobody can lock the name we remove
  ::close(fd_);
}

// ----------------------------------------------------------------------------------------
// OutputPlan

OutputPlan::OutputPlan() = default;
OutputPlan::~OutputPlan() = default;

void OutputPlan::add(Output output) {
  for (const Output& o : outputs_)
    if (o.path == output.path) return;
  outputs_.push_back(std::move(output));
}

void OutputPlan::input(const std::string& path) {
  if (!path.empty()) inputs_.push_back(path);
}

void OutputPlan::file(const std::string& path, bool lock) {
  add({path, true, lock, false, {}});
  add({path + ".partial", false, false, false, {}});
  if (lock) add({path + ".lock", false, false, false, {}});
}

void OutputPlan::folder(const std::string& path) {
  const std::string name = without_trailing_slash(path);
  add({name, true, true, false, {}});
  add({name + ".lock", false, false, false, {}});
}

void OutputPlan::report_folder(const std::string& path, const std::string& kind) {
  const std::string name = without_trailing_slash(path);
  add({name, true, false, true, kind});
  add({name + ".partial", false, false, true, kind});
  add({name + ".incomplete", false, false, true, kind});
  add({name + ".old", false, false, true, kind});
  add({name + ".lock", false, false, false, {}});
}

std::vector<std::string> OutputPlan::output_names() const {
  std::vector<std::string> names;
  for (const Output& o : outputs_) names.push_back(o.path);
  return names;
}

void OutputPlan::claim(const std::string& option) {
  for (const Output& o : outputs_) {
    if (!o.named) continue;
    const std::string name = fs::path(o.path).filename().string();
    if (name.ends_with(".partial") || name.ends_with(".lock"))
      throw Error(fmt::format(
          "{} {}: names ending in .partial or .lock are the program's own temporary files "
          "(removed or replaced without asking); give another name",
          option, o.path));
  }
  struct Read {
    std::string path;
    Identity id;
  };
  std::vector<Read> reads;
  for (const std::string& in : inputs_)
    if (const auto id = identity_of(in)) reads.push_back({in, *id});
  for (const Output& o : outputs_) {
    const auto id = identity_of(o.path);
    if (!id) continue;
    for (const Read& r : reads)
      if (*id == r.id)
        throw Error(fmt::format(
            "the output {} is the input {}: writing it would destroy the input; give another "
            "{}",
            o.path, r.path, option));
  }
  // A folder replaced as a whole takes everything in it: no input, and not the folder the
  // program runs in.
  std::error_code ec;
  const std::string here = fs::current_path(ec).string();
  for (const Output& o : outputs_) {
    if (!o.replaced_folder) continue;
    const auto id = identity_of(o.path);
    if (!id) continue;
    auto holds = [&](const std::string& path) {
      for (const fs::path& f : holding_folders(path))
        if (identity_of(f.string()) == id) return true;
      return false;
    };
    for (const Read& r : reads)
      if (holds(r.path))
        throw Error(fmt::format(
            "the output folder {} holds the input {}: replacing the folder would destroy the "
            "input; give another {}",
            o.path, r.path, option));
    if (!here.empty() && (identity_of(here) == id || holds(here)))
      throw Error(fmt::format(
          "the output folder {} holds the working folder {}: replacing it would pull the "
          "folder away from under the program; give another {}",
          o.path, here, option));
  }
  for (const Output& o : outputs_)
    if (!o.kind.empty())
      require_replaceable(o.path, o.kind,
                          o.named ? option : fmt::format("the name that {} uses,", option));
  for (const Output& o : outputs_)
    if (o.lock) locks_.push_back(std::make_unique<OutputLock>(o.path));
}

// ----------------------------------------------------------------------------------------
// StagedFolder

StagedFolder::StagedFolder(std::string folder, std::string kind)
    : folder_(without_trailing_slash(std::move(folder))), kind_(std::move(kind)) {
  const std::string last = fs::path(folder_).filename().string();
  if (folder_.empty() || last == "." || last == ".." || folder_ == "/")
    throw Error(fmt::format(
        "-o {}: a {} report is a folder of its own; give it a name (e.g. {}_report)",
        folder_.empty() ? "\"\"" : folder_, kind_, kind_ == "model accuracy" ? "model" : kind_));
  staging_ = folder_ + ".partial";
  std::error_code ec;
  const fs::path parent = fs::path(folder_).parent_path();
  if (!parent.empty()) fs::create_directories(parent, ec);
  if (ec)
    throw Error(fmt::format("cannot create the folder {} (for {}): {}", parent.string(), folder_,
                            ec.message()));
  lock_ = std::make_unique<OutputLock>(folder_);
  require_replaceable(folder_, kind_, "-o");
  for (const char* suffix : {".partial", ".incomplete", ".old"})
    require_replaceable(folder_ + suffix, kind_, fmt::format("the name that -o {} uses,", folder_));
  // A staging folder of this kind left by a killed or failed run holds nothing anyone
  // refers to.
  fs::remove_all(staging_, ec);
  if (!ec) fs::create_directories(staging_, ec);
  if (ec)
    throw Error(
        fmt::format("cannot create the folder {} (where {} is written before it is "
                    "moved into place): {}",
                    staging_, folder_, ec.message()));
  write_marker(staging_, kind_, "staging");
}

StagedFolder::~StagedFolder() {
  if (committed_ || keep_) return;
  std::error_code ec;
  fs::remove_all(staging_, ec);  // a destructor must not throw; a leftover says .partial
}

std::string StagedFolder::destination(bool complete) const {
  if (!complete && folder_state(folder_, kind_) == FolderState::ours_complete)
    return folder_ + ".incomplete";
  return folder_;
}

std::string StagedFolder::commit(bool complete) {
  require(!committed_, folder_ + ": already committed");
  std::string target = destination(complete);
  write_marker(staging_, kind_, complete ? "complete" : "incomplete");
  // Checked again: the names were checked when staging began, but the run took time.
  require_replaceable(target, kind_, "-o");
  move_into_place(staging_, target, kind_);
  committed_ = true;
  return target;
}

}  // namespace shakedown::io
