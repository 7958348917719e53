#include "common/digest.hpp"

#include <fmt/format.h>

namespace shakedown {

std::string digest_text(std::uint64_t digest) {
  return fmt::format("{:016x}", digest);
}

bool parse_digest(std::string_view text, std::uint64_t* digest) noexcept {
  if (text.size() != 16) return false;
  std::uint64_t value = 0;
  for (const char c : text) {
    int nibble = 0;
    if (c >= '0' && c <= '9')
      nibble = c - '0';
    else if (c >= 'a' && c <= 'f')
      nibble = c - 'a' + 10;
    else
      return false;
    value = value << 4 | static_cast<std::uint64_t>(nibble);
  }
  *digest = value;
  return true;
}

}  // namespace shakedown
