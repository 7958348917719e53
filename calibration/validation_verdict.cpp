// The validation misfit judged against its noise (validation_verdict.hpp has the statistics,
// docs/calibration.md §4 their derivation).
#include "calibration/validation_verdict.hpp"

#include <fmt/format.h>

#include <boost/math/distributions/fisher_f.hpp>

#include <algorithm>
#include <cmath>
#include <map>
#include <utility>

namespace shakedown::calibration {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// One (group, measure) block's sums.
struct Block {
  std::vector<ComparedPoint> points;
  double residual_squares = 0.0;  ///< Σ e²
  double floor_sum = 0.0;         ///< Σ f_i
  bool noisy = true;              ///< every point has a noise estimate
};

/// eᵀ R e for the AR(1) correlation matrix R_ij = φ^|i−j|, in one pass: with
/// h_i = Σ_{j<i} φ^(i−j) e_j = φ (h_(i−1) + e_(i−1)), eᵀ R e = Σ e_i² + 2 Σ e_i h_i.
double ar1_quadratic_form(const std::vector<ComparedPoint>& points, double lag1) {
  double sum = 0.0, h = 0.0, previous = 0.0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const double e = points[i].relative_residual;
    if (i > 0) h = lag1 * (h + previous);
    sum += e * e + 2.0 * e * h;
    previous = e;
  }
  return sum;
}

}  // namespace

std::string to_string(ValidationDecision decision) {
  switch (decision) {
    case ValidationDecision::pass:
      return "pass";
    case ValidationDecision::fail:
      return "fail";
    case ValidationDecision::undecided:
      return "undecided";
    default:
      return "not judged";
  }
}

double squared_correlation_sum(int points, double lag1) {
  if (points <= 0) return 0.0;
  // Σ_ij a^|i−j| = K + 2 Σ_{k=1}^{K−1} (K − k) a^k with a = φ², summed term by term (exact
  // for a = 1, where the closed form divides by 0).
  const double a = std::min(1.0, lag1 * lag1);
  double sum = points, power = 1.0;
  for (int k = 1; k < points; ++k) {
    power *= a;
    if (power < 1e-300) break;
    sum += 2.0 * (points - k) * power;
  }
  return sum;
}

double effective_points(int points, double lag1) {
  const double q = squared_correlation_sum(points, lag1);
  return q > 0.0 ? static_cast<double>(points) * points / q : 0.0;
}

double noise_lag1_correlation(const std::vector<ComparedPoint>& block) {
  // Σ d_i d_(i+1) over the geometric mean of the two ranges' squares (i < K and i > 1): the
  // plain Σ d_i d_(i+1) / Σ d_i² is biased low about twice as much for a few tens of points.
  double lagged = 0.0, head = 0.0, tail = 0.0;
  for (std::size_t i = 0; i + 1 < block.size(); ++i) {
    const std::vector<double>& d = block[i].deviations;
    const std::vector<double>& next = block[i + 1].deviations;
    if (next.size() != d.size()) continue;
    for (std::size_t k = 0; k < d.size(); ++k) {
      lagged += d[k] * next[k];
      head += d[k] * d[k];
      tail += next[k] * next[k];
    }
  }
  if (!(head > 0.0 && tail > 0.0)) return 0.0;
  // Less biased still after (K + 1)/K: its bias is about −φ/K for 20–50 points.
  const double k = static_cast<double>(block.size());
  return std::clamp(lagged / std::sqrt(head * tail) * (k + 1.0) / k, -1.0, 1.0);
}

double f_quantile(double nu1, double nu2, double probability) {
  if (!(nu1 > 0.0 && nu2 > 0.0 && std::isfinite(nu1) && std::isfinite(nu2))) return kNaN;
  return boost::math::quantile(boost::math::fisher_f_distribution<double>(nu1, nu2), probability);
}

double projected_std_error(const ValidationVerdict& v, int samples) {
  if (samples < 2 || v.judged.empty()) return kNaN;
  const double n = samples;
  double count = 0.0;
  std::vector<double> unit_sd(v.units, 0.0);
  for (const VerdictBlock& b : v.judged) {
    const double f = b.floor * b.samples / n;  // the floor falls as 1/n
    unit_sd[b.unit] += std::sqrt(4.0 * f * b.systematic_form +
                                 2.0 * f * f * b.squared_correlation_sum * n / (n - 1.0));
    count += static_cast<double>(b.points);
  }
  double variance = 0.0;
  for (double sd : unit_sd) variance += sd * sd;
  return std::sqrt(variance) / count;
}

ValidationVerdict validation_not_judged(std::string reason) {
  ValidationVerdict v;
  v.reason = std::move(reason);
  return v;
}

ValidationVerdict validation_infeasible(const std::string& why) {
  std::string brief = why;
  const std::size_t open = brief.find(" ("), close = brief.rfind(')');
  if (open != std::string::npos && close != std::string::npos && close > open)
    brief.erase(open, close - open + 1);
  return validation_not_judged("the model is infeasible on them: " + brief);
}

ValidationVerdict judge_validation(const std::vector<ComparedPoint>& points, double goal) {
  if (points.empty()) return validation_not_judged("nothing is compared on the validation runs");
  std::map<std::pair<int, int>, Block> blocks;  // in the order (group, measure)
  for (const ComparedPoint& p : points) {
    if (!std::isfinite(p.relative_residual))
      return validation_not_judged("a compared residual is not finite");
    Block& b = blocks[{p.group, p.measure}];
    b.points.push_back(p);
    b.noisy = b.noisy && p.floor > 0.0 && std::isfinite(p.floor) && p.samples >= 2;
  }
  ValidationVerdict v;
  v.goal = goal;
  // Units: groups linked by a shared known sample (union–find over the groups).
  std::map<int, int> parent;
  const auto root = [&](int g) {
    while (parent[g] != g) g = parent[g] = parent[parent[g]];
    return g;
  };
  std::map<std::int64_t, int> group_of_seed;
  for (const auto& [key, b] : blocks) {
    if (!b.noisy) continue;
    parent.try_emplace(key.first, key.first);
    for (std::int64_t seed : b.points.front().sample_seeds) {
      if (seed < 0) continue;
      const auto [it, fresh] = group_of_seed.try_emplace(seed, key.first);
      if (!fresh) parent[root(key.first)] = root(it->second);
    }
  }
  std::map<int, int> unit_of_root;
  double residual_squares = 0.0, floor_sum = 0.0;
  for (auto& [key, b] : blocks) {
    const int k = static_cast<int>(b.points.size());
    if (!b.noisy) {
      v.points_left_out += k;
      continue;
    }
    VerdictBlock j;
    j.group = key.first;
    j.measure = key.second;
    j.unit = unit_of_root.try_emplace(root(key.first), static_cast<int>(unit_of_root.size()))
                 .first->second;
    j.points = k;
    j.samples = b.points.front().samples;
    for (const ComparedPoint& p : b.points) {
      b.residual_squares += p.relative_residual * p.relative_residual;
      b.floor_sum += p.floor;
      j.samples = std::min(j.samples, p.samples);
    }
    j.misfit = b.residual_squares / k;
    j.floor = b.floor_sum / k;
    j.lag1 = noise_lag1_correlation(b.points);
    j.squared_correlation_sum = squared_correlation_sum(k, j.lag1);
    // b_bᵀ R b_b, unbiased from the residuals: E[eᵀRe] = bᵀRb + tr(R · f R) = bᵀRb + f Q.
    j.systematic_form =
        std::max(0.0, ar1_quadratic_form(b.points, j.lag1) - j.floor * j.squared_correlation_sum);
    residual_squares += b.residual_squares;
    floor_sum += b.floor_sum;
    v.points += k;
    v.samples = std::max(v.samples, j.samples);
    v.lag1_min = v.judged.empty() ? j.lag1 : std::min(v.lag1_min, j.lag1);
    v.lag1_max = v.judged.empty() ? j.lag1 : std::max(v.lag1_max, j.lag1);
    v.judged.push_back(j);
  }
  v.units = static_cast<int>(unit_of_root.size());
  if (v.points == 0) {
    v.reason =
        "no validation run has a noise estimate (each group is a single run, or its samples "
        "agree exactly), so its misfit cannot be told apart from noise";
    return v;
  }
  // Standard deviations add within a unit (fully correlated at worst), variances between.
  std::vector<double> sd_misfit(v.units, 0.0), sd_floor(v.units, 0.0), sd_systematic(v.units, 0.0);
  for (const VerdictBlock& b : v.judged) {
    const double f = b.floor, q = b.squared_correlation_sum, n = b.samples;
    sd_misfit[b.unit] += f * std::sqrt(q);
    sd_floor[b.unit] += f * std::sqrt(q / (n - 1.0));
    sd_systematic[b.unit] +=
        std::sqrt(4.0 * f * b.systematic_form + 2.0 * f * f * q * n / (n - 1.0));
  }
  double nu1_denominator = 0.0, nu2_denominator = 0.0, variance = 0.0;
  for (int u = 0; u < v.units; ++u) {
    nu1_denominator += sd_misfit[u] * sd_misfit[u];
    nu2_denominator += sd_floor[u] * sd_floor[u];
    variance += sd_systematic[u] * sd_systematic[u];
  }
  const double count = static_cast<double>(v.points);
  v.misfit = residual_squares / count;
  v.noise_floor = floor_sum / count;
  v.ratio = v.misfit / v.noise_floor;
  v.nu1 = floor_sum * floor_sum / nu1_denominator;
  v.nu2 = floor_sum * floor_sum / nu2_denominator;
  v.critical_value = f_quantile(v.nu1, v.nu2, kNoiseTestLevel);
  v.consistent_with_noise = v.ratio <= v.critical_value;
  v.systematic = v.misfit - v.noise_floor;
  v.std_error = std::sqrt(variance) / count;
  const auto decided = [&](double se) {
    if (v.systematic + kDecisionQuantile * se <= goal) return ValidationDecision::pass;
    if (v.systematic - kDecisionQuantile * se > goal) return ValidationDecision::fail;
    return ValidationDecision::undecided;
  };
  v.decision = decided(v.std_error);
  if (v.decision == ValidationDecision::undecided) {
    v.out_of_reach = true;
    for (int n = v.samples + 1; n <= kSamplesOutOfReach && v.out_of_reach; ++n)
      if (decided(projected_std_error(v, n)) != ValidationDecision::undecided) {
        v.samples_needed = n;
        v.out_of_reach = false;
      }
  }
  return v;
}

std::string validation_verdict_text(const ValidationVerdict& v) {
  if (v.decision == ValidationDecision::not_judged)
    return fmt::format("Validation against its noise: NOT JUDGED ({}).", v.reason);
  const auto num = [](double x, int digits = 3) {
    return std::isfinite(x) ? fmt::format("{:.{}g}", x, digits) : std::string("—");
  };
  std::string decision;
  switch (v.decision) {
    case ValidationDecision::pass:
      decision = "PASS";
      break;
    case ValidationDecision::fail:
      decision = "FAIL";
      break;
    default:
      decision = v.out_of_reach
                     ? fmt::format("UNDECIDED (more than {} samples per amplitude would decide it)",
                                   kSamplesOutOfReach)
                     : fmt::format(
                           "UNDECIDED (about {} samples per amplitude would decide it, "
                           "{} now)",
                           v.samples_needed, v.samples);
  }
  const std::string left_out =
      v.points_left_out > 0
          ? fmt::format(" (over the {} of {} compared points with a noise estimate)", v.points,
                        v.points + v.points_left_out)
          : std::string();
  return fmt::format(
      "Validation against its noise{}: T = V/F = {} (V = {}, F = {}), {} the {:g} % critical "
      "value {} of F(ν1 = {}, ν2 = {}) (ν: effective independent points, the noise correlating "
      "along the cycles with lag-1 {} and counted as shared by what one sample runs), so the "
      "misfit is {}; its systematic part "
      "D = V − F = {} ± {} against the goal {}: {}.",
      left_out, num(v.ratio), num(v.misfit), num(v.noise_floor),
      v.consistent_with_noise ? "within" : "ABOVE", 100.0 * kNoiseTestLevel, num(v.critical_value),
      num(v.nu1), num(v.nu2),
      v.lag1_min == v.lag1_max ? num(v.lag1_min, 2)
                               : fmt::format("{} … {}", num(v.lag1_min, 2), num(v.lag1_max, 2)),
      v.consistent_with_noise ? "what noise alone would give" : "more than noise",
      num(v.systematic), num(v.std_error, 2), v.goal, decision);
}

}  // namespace shakedown::calibration
