#pragma once
/// @file
/// Four-lane double vectors for the step's pair kernel (docs/dem.md, "The time step"), in
/// GCC's vector extensions: the same source compiles to two SSE2 instructions per operation
/// in the default build and to one AVX instruction in a function compiled for AVX2
/// (system_step.cpp chooses at run time). Every operation is the IEEE operation of the
/// scalar code lane by lane (no reassociation, no approximate reciprocal), so a lane gives
/// the bits the scalar expression gives; the helpers also take doubles, so that the contact
/// model is written once for both (contact_model.hpp).

#include <cmath>
#include <cstdint>
#include <cstring>

// These helpers, and every function of the contact model that takes a Vd, are always
// inlined, so no call passes a Vd by value: GCC's note that such a call's ABI changed in
// GCC 4.6 concerns none that exists (the test dem_no_vector_calls checks it).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpsabi"

namespace shakedown::dem::simd {

inline constexpr int kLanes = 4;

using Vd = double __attribute__((vector_size(32)));
/// A lane mask, as comparisons of Vd give it: −1 (all bits) or 0 per lane.
using Vm = std::int64_t __attribute__((vector_size(32)));

[[gnu::always_inline]] inline Vd splat(double v) {
  return Vd{v, v, v, v};
}
template <class T>
[[gnu::always_inline]] inline T broadcast(double v) {
  if constexpr (sizeof(T) == sizeof(double)) {
    return v;
  } else {
    return splat(v);
  }
}

// std::max, std::min and std::clamp, with their exact rules for equal and unordered
// arguments (std::max(a, b) is a unless a < b).
[[gnu::always_inline]] inline double max(double a, double b) {
  return a < b ? b : a;
}
[[gnu::always_inline]] inline Vd max(Vd a, Vd b) {
  return a < b ? b : a;
}
[[gnu::always_inline]] inline double min(double a, double b) {
  return b < a ? b : a;
}
[[gnu::always_inline]] inline Vd min(Vd a, Vd b) {
  return b < a ? b : a;
}
[[gnu::always_inline]] inline double clamp(double v, double lo, double hi) {
  return v < lo ? lo : (hi < v ? hi : v);
}
[[gnu::always_inline]] inline Vd clamp(Vd v, Vd lo, Vd hi) {
  return v < lo ? lo : (hi < v ? hi : v);
}
[[gnu::always_inline]] inline double abs(double v) {
  return std::fabs(v);
}
[[gnu::always_inline]] inline Vd abs(Vd v) {
  Vm bits;
  std::memcpy(&bits, &v, sizeof v);
  bits &= Vm{} + INT64_MAX;  // clears the sign bit, as fabs does
  std::memcpy(&v, &bits, sizeof v);
  return v;
}
/// Lane by lane: GCC turns it into one vector square root (sqrtpd / vsqrtpd) under
/// -fno-math-errno.
[[gnu::always_inline]] inline double sqrt(double v) {
  return std::sqrt(v);
}
[[gnu::always_inline]] inline Vd sqrt(Vd v) {
  return Vd{std::sqrt(v[0]), std::sqrt(v[1]), std::sqrt(v[2]), std::sqrt(v[3])};
}

/// a b + c rounded once (IEEE fusedMultiplyAdd), lane by lane: the same bits with or
/// without an FMA instruction. Under an FMA target GCC makes it one vfmadd; without, each
/// lane is a call of the C library's fma (which uses the instruction where the processor
/// has it, and is exact in software otherwise).
[[gnu::always_inline]] inline double fma(double a, double b, double c) {
  return std::fma(a, b, c);
}
[[gnu::always_inline]] inline Vd fma(Vd a, Vd b, Vd c) {
  return Vd{std::fma(a[0], b[0], c[0]), std::fma(a[1], b[1], c[1]), std::fma(a[2], b[2], c[2]),
            std::fma(a[3], b[3], c[3])};
}

/// a b + c: fused (fma) or a multiply and an add.
template <bool Fused, class T>
[[gnu::always_inline]] inline T mul_add(T a, T b, T c) {
  if constexpr (Fused) {
    return fma(a, b, c);
  } else {
    return a * b + c;
  }
}

/// m ? a : b per lane.
[[gnu::always_inline]] inline Vd select(Vm m, Vd a, Vd b) {
  return m ? a : b;
}
[[gnu::always_inline]] inline bool any(Vm m) {
  return (m[0] | m[1] | m[2] | m[3]) != 0;
}

[[gnu::always_inline]] inline Vd load(const double* p) {
  Vd v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
[[gnu::always_inline]] inline void store(double* p, Vd v) {
  std::memcpy(p, &v, sizeof v);
}
/// a[index[l]] per lane.
template <class Index>
[[gnu::always_inline]] inline Vd gather(const double* a, const Index (&index)[kLanes]) {
  return Vd{a[index[0]], a[index[1]], a[index[2]], a[index[3]]};
}
/// The indices of a group of lanes from `first` whose first `valid` lanes (1 … kLanes)
/// hold the group's items: a short group repeats its last item in the remaining lanes, so
/// that they compute on real data (their results are not stored) and read nothing beyond
/// the end.
template <class Index>
[[gnu::always_inline]] inline void group_lanes(Index first, int valid, Index (&lane)[kLanes]) {
  for (int l = 0; l < kLanes; ++l) lane[l] = first + static_cast<Index>(l < valid ? l : valid - 1);
}
/// Lanes where the byte flag is set.
template <class Index>
[[gnu::always_inline]] inline Vm flags(const std::uint8_t* a, const Index (&index)[kLanes]) {
  return Vm{a[index[0]] != 0, a[index[1]] != 0, a[index[2]] != 0, a[index[3]] != 0} != 0;
}

}  // namespace shakedown::dem::simd

#pragma GCC diagnostic pop
