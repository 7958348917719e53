// Output paths checked before any work.
#include <filesystem>
#include <system_error>

#include <fmt/format.h>

#include "cli/commands.hpp"
#include "common/error.hpp"

namespace shakedown::cli {

void refuse_output_over_input(const std::string& output, const std::vector<std::string>& inputs) {
  namespace fs = std::filesystem;
  for (const std::string& input : inputs) {
    if (input.empty()) continue;
    std::error_code ec;
    // Only an existing output can be an existing input; fs::equivalent sees through
    // different spellings, links and relative paths.
    if (fs::exists(output, ec) && fs::equivalent(output, input, ec) && !ec)
      throw Error(
          fmt::format("the output {} is the input {}: writing it would destroy the "
                      "input; give another -o",
                      output, input));
  }
}

std::unique_ptr<io::OutputLock> lock_output_folder(const std::string& folder) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path parent = fs::path(folder).parent_path();
  if (!parent.empty()) fs::create_directories(parent, ec);
  if (ec)
    throw Error(fmt::format("cannot create the folder {} (for {}): {}", parent.string(), folder,
                            ec.message()));
  if (fs::exists(folder, ec) && !fs::is_directory(folder, ec))
    throw Error(fmt::format("-o {} is an existing file, not a folder; give another -o", folder));
  return std::make_unique<io::OutputLock>(folder);
}

}  // namespace shakedown::cli
