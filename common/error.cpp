#include "common/error.hpp"

#include <filesystem>

namespace shakedown {

Error::Error(const std::string& message, SourceLocation origin)
    : std::runtime_error(message),
      where_(std::filesystem::path(origin.file_name()).filename().string() + ":" +
             std::to_string(origin.line())) {}

NumericalFailure::NumericalFailure(const std::string& message, double time, SourceLocation origin)
    : Error(message, origin), time_(time) {}

}  // namespace shakedown
