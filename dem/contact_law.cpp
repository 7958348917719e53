#include "dem/contact_law.hpp"

#include <array>

namespace shakedown::dem {

namespace {
// 16-point Gauss–Legendre nodes and weights on [-1, 1] (positive half; symmetric).
constexpr std::array<double, 8> kNodes = {0.0950125098376374401853193, 0.2816035507792589132304605,
                                          0.4580167776572273863424194, 0.6178762444026437484466718,
                                          0.7554044083550030338951012, 0.8656312023878317438804679,
                                          0.9445750230732325760779884, 0.9894009349916499325961542};
constexpr std::array<double, 8> kWeights = {
    0.1894506104550684962853967, 0.1826034150449235888667637, 0.1691565193950025381893121,
    0.1495959888165767320815017, 0.1246289712555338720524763, 0.0951585116824927848099251,
    0.0622535239386478928628438, 0.0271524594117540948517806};
}  // namespace

double overlap_area_energy(double k_n, double a, double b, double s) {
  const double contact = a + b;
  if (s >= contact) return 0.0;
  // U = k/(2(a+b)) ∫_s^{a+b} A(s') ds' with s' = (a+b) − u², ds' = −2u du.
  const double u_max = std::sqrt(contact - s);
  const double half = 0.5 * u_max;
  double sum = 0.0;
  for (std::size_t k = 0; k < kNodes.size(); ++k) {
    for (double sign : {-1.0, 1.0}) {
      const double u = half * (1.0 + sign * kNodes[k]);
      sum += kWeights[k] * overlap_area(a, b, contact - u * u) * 2.0 * u;
    }
  }
  return k_n / (2.0 * contact) * sum * half;
}

}  // namespace shakedown::dem
