#include "common/output.hpp"

#include <fcntl.h>     // AT_FDCWD
#include <stdio.h>     // renameat2, RENAME_EXCHANGE (glibc ≥ 2.28)
#include <sys/file.h>  // flock
#include <sys/stat.h>  // stat
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <system_error>

#include <fmt/format.h>

#include "common/error.hpp"

namespace shakedown::io {

namespace fs = std::filesystem;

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

StagedFolder::StagedFolder(std::string folder)
    : folder_(std::move(folder)), staging_(folder_ + ".partial") {
  std::error_code ec;
  const fs::path parent = fs::path(folder_).parent_path();
  if (!parent.empty()) fs::create_directories(parent, ec);
  if (ec)
    throw Error(fmt::format("cannot create the folder {} (for {}): {}", parent.string(), folder_,
                            ec.message()));
  lock_ = std::make_unique<OutputLock>(folder_);
  // A staging folder left by a killed run holds nothing anyone refers to.
  fs::remove_all(staging_, ec);
  if (!ec) fs::create_directories(staging_, ec);
  if (ec)
    throw Error(
        fmt::format("cannot create the folder {} (where {} is written before it is "
                    "moved into place): {}",
                    staging_, folder_, ec.message()));
}

StagedFolder::~StagedFolder() {
  if (committed_ || keep_) return;
  std::error_code ec;
  fs::remove_all(staging_, ec);  // a destructor must not throw; a leftover says .partial
}

void StagedFolder::commit() {
  require(!committed_, folder_ + ": already committed");
  std::error_code ec;
  const fs::file_status status = fs::symlink_status(folder_, ec);
  if (fs::exists(status)) {
    require(fs::is_directory(status),
            fmt::format("{} exists and is not a folder; it is left alone, and the results are "
                        "in {}",
                        folder_, staging_));
    // One step: readers see the old folder or the new one, never a mixture or nothing.
    if (renameat2(AT_FDCWD, staging_.c_str(), AT_FDCWD, folder_.c_str(), RENAME_EXCHANGE) != 0) {
      const int error = errno;
      // A file system without RENAME_EXCHANGE: move the old folder aside, then the new in.
      if (error != EINVAL && error != ENOSYS)
        throw Error(fmt::format("cannot move {} to {}: {}; the results are in {}", staging_,
                                folder_, std::strerror(error), staging_));
      const std::string old = folder_ + ".old";
      fs::remove_all(old, ec);
      fs::rename(folder_, old, ec);
      if (!ec) fs::rename(staging_, folder_, ec);
      if (ec)
        throw Error(fmt::format("cannot move {} to {}: {}; the results are in {}", staging_,
                                folder_, ec.message(), staging_));
      fs::remove_all(old, ec);
    } else {
      fs::remove_all(staging_, ec);  // now the old folder's contents
    }
  } else {
    fs::rename(staging_, folder_, ec);
    if (ec)
      throw Error(fmt::format("cannot move {} to {}: {}; the results are in {}", staging_, folder_,
                              ec.message(), staging_));
  }
  committed_ = true;
}

}  // namespace shakedown::io
