#include "common/output.hpp"

#include <fcntl.h>     // AT_FDCWD
#include <stdio.h>     // renameat2, RENAME_EXCHANGE (glibc ≥ 2.28)
#include <sys/stat.h>  // stat

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <system_error>

#include <fmt/format.h>

#include "common/error.hpp"

namespace shakedown::io {

namespace fs = std::filesystem;

StagedFolder::StagedFolder(std::string folder)
    : folder_(std::move(folder)), staging_(folder_ + ".partial") {
  std::error_code ec;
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
