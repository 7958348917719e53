#pragma once
/// @file
/// Program version, from CMake's project(VERSION).

namespace shakedown {
inline constexpr const char* kVersion = SHAKEDOWN_VERSION_STRING;
}  // namespace shakedown
