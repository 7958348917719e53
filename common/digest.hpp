#pragma once
/// @file
/// A content digest: 64-bit FNV-1a (Fowler–Noll–Vo, variant 1a) over bytes. It is not a
/// cryptographic hash: it tells a file that changed after it was written (flipped or lost
/// bytes, an edit) from the one that was written, which is all an integrity check of our own
/// outputs needs. One changed byte always changes the digest (each step is a bijection of the
/// state), and two digests of different content collide with probability about 2^-64.

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace shakedown {

/// Incremental FNV-1a 64: update() with the bytes in order, then value().
class Fnv1a64 {
 public:
  void update(const void* data, std::size_t size) noexcept {
    const auto* bytes = static_cast<const unsigned char*>(data);
    for (std::size_t k = 0; k < size; ++k) {
      state_ ^= bytes[k];
      state_ *= kPrime;
    }
  }
  void update(std::string_view text) noexcept { update(text.data(), text.size()); }
  [[nodiscard]] std::uint64_t value() const noexcept { return state_; }

 private:
  static constexpr std::uint64_t kOffsetBasis = 0xcbf29ce484222325ULL;
  static constexpr std::uint64_t kPrime = 0x100000001b3ULL;
  std::uint64_t state_ = kOffsetBasis;
};

/// The digest of `text`.
inline std::uint64_t fnv1a64(std::string_view text) noexcept {
  Fnv1a64 h;
  h.update(text);
  return h.value();
}

/// A digest as 16 lowercase hexadecimal digits.
std::string digest_text(std::uint64_t digest);

/// Reads 16 hexadecimal digits; false if `text` is not that.
bool parse_digest(std::string_view text, std::uint64_t* digest) noexcept;

}  // namespace shakedown
