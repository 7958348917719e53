#include "calibration/reference_limits.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>

#include <fmt/format.h>

#include "calibration/refinement.hpp"
#include "common/error.hpp"

namespace shakedown::calibration {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::string field;
  std::istringstream in(line);
  while (std::getline(in, field, ',')) out.push_back(field);
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

/// The placement limits_csv wrote (to_string(OnsetPlacement)).
bool placement_from(const std::string& text, OnsetPlacement& out) {
  for (OnsetPlacement p : {OnsetPlacement::estimated, OnsetPlacement::above, OnsetPlacement::below,
                           OnsetPlacement::between, OnsetPlacement::unplaced})
    if (to_string(p) == text) {
      out = p;
      return true;
    }
  return false;
}

/// The range an estimate puts its onset in: its interval or bound, or none.
bool range_of(const OnsetEstimate& e, double& low, double& high) {
  if (e.runs <= 0 || std::isnan(e.low) || std::isnan(e.high)) return false;
  switch (e.placement) {
    case OnsetPlacement::estimated:
    case OnsetPlacement::between:
      low = e.low;
      high = e.high;
      return true;
    case OnsetPlacement::above:
      low = e.low;
      high = kInf;
      return true;
    case OnsetPlacement::below:
      low = 0.0;
      high = e.high;
      return true;
    case OnsetPlacement::unplaced:
      return false;
  }
  return false;
}

}  // namespace

ReferenceLimits read_reference_limits(const std::string& file) {
  std::ifstream in(file);
  require(in.good(), fmt::format("{}: cannot read the reference limits table", file));
  std::string line;
  // A table saved on Windows ends its lines with CR LF.
  const auto next_line = [&] {
    if (!std::getline(in, line)) return false;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    return true;
  };
  require(next_line(),
          fmt::format("{}: empty; a limits table (sweep_limits.csv) was expected", file));
  std::map<std::string, std::size_t> column;
  const std::vector<std::string> header = split(line);
  for (std::size_t i = 0; i < header.size(); ++i)
    column[header[i].substr(0, header[i].find(" ["))] = i;
  for (const char* name : {"onset", "placement", "median", "low", "high", "spread_ln", "runs",
                           "beyond", "samples", "level"})
    require(column.count(name) > 0,
            fmt::format("{}:1: no column \"{}\": not a limits table as `dem sweep` writes it "
                        "(sweep_limits.csv)",
                        file, name));
  ReferenceLimits out;
  out.file = file;
  int line_number = 1;
  while (next_line()) {
    ++line_number;
    if (line.empty()) continue;
    const std::vector<std::string> f = split(line);
    const auto field = [&](const char* name) -> const std::string& {
      const std::size_t i = column.at(name);
      require(i < f.size(),
              fmt::format("{}:{}: no field \"{}\" (column {})", file, line_number, name, i + 1));
      return f[i];
    };
    const auto number = [&](const char* name) {
      const std::string& text = field(name);
      try {
        std::size_t used = 0;
        const double x = std::stod(text, &used);
        if (used == text.size()) return x;
      } catch (const std::exception&) {
      }
      throw Error(fmt::format("{}:{}: column \"{}\": \"{}\" is not a number", file, line_number,
                              name, text));
    };
    const auto whole = [&](const char* name) {
      const double x = number(name);
      require(x >= 0.0 && x <= 1e9 && x == std::floor(x),
              fmt::format("{}:{}: column \"{}\": {} is not a count (0 … 1e9)", file, line_number,
                          name, field(name)));
      return static_cast<int>(x);
    };
    ReferenceOnset r;
    const std::string& name = field("onset");
    const auto known =
        std::find_if(kOnsets.begin(), kOnsets.end(), [&](Onset o) { return to_string(o) == name; });
    require(known != kOnsets.end(),
            fmt::format("{}:{}: unknown onset \"{}\" (plastic shakedown, ratcheting, "
                        "incremental collapse)",
                        file, line_number, name));
    r.onset = *known;
    require(std::none_of(out.onsets.begin(), out.onsets.end(),
                         [&](const ReferenceOnset& o) { return o.onset == r.onset; }),
            fmt::format("{}:{}: the onset \"{}\" a second time", file, line_number, name));
    require(placement_from(field("placement"), r.estimate.placement),
            fmt::format("{}:{}: unknown placement \"{}\" (estimated, above, below, between, not "
                        "placed)",
                        file, line_number, field("placement")));
    r.estimate.median = number("median");
    r.estimate.low = number("low");
    r.estimate.high = number("high");
    r.estimate.spread = number("spread_ln");
    r.estimate.level = number("level");
    // What the table does not hold is not known (null in report.json, not 0).
    const auto optional = [&](const char* name) {
      return column.count(name) > 0 ? number(name) : std::numeric_limits<double>::quiet_NaN();
    };
    r.estimate.chi2_quantile = optional("chi2_quantile");
    r.estimate.threshold = optional("threshold");
    r.estimate.amplitude_min = r.estimate.amplitude_max = std::numeric_limits<double>::quiet_NaN();
    r.estimate.runs = whole("runs");
    r.estimate.beyond = whole("beyond");
    r.estimate.samples = whole("samples");
    out.runs = std::max(out.runs, r.estimate.runs);
    out.samples = std::max(out.samples, r.estimate.samples);
    out.onsets.push_back(r);
  }
  require(!out.onsets.empty(), fmt::format("{}: no onset in the table", file));
  return out;
}

std::string to_string(ReferenceRelation relation) {
  switch (relation) {
    case ReferenceRelation::not_compared:
      return "—";
    case ReferenceRelation::inside:
      return "inside the reference's";
    case ReferenceRelation::contains:
      return "contains the reference's";
    case ReferenceRelation::overlaps:
      return "overlaps it";
    case ReferenceRelation::disjoint:
      return "disjoint";
  }
  return "?";
}

std::vector<ReferenceComparison> compare_with_reference(const DemLimits& limits,
                                                        const ReferenceLimits& reference) {
  std::vector<ReferenceComparison> out;
  for (Onset onset : kOnsets) {
    ReferenceComparison c;
    c.onset = onset;
    bool any = false;
    for (const AmplitudeInterval& iv : limits.limits)
      if (iv.onset == onset) {
        c.here = iv.estimate;
        any = true;
      }
    for (const ReferenceOnset& r : reference.onsets)
      if (r.onset == onset) {
        c.reference = r.estimate;
        any = true;
      }
    if (!any) continue;
    c.width_here = onset_width(c.here);
    c.width_reference = onset_width(c.reference);
    double a0 = 0.0, a1 = 0.0, b0 = 0.0, b1 = 0.0;
    if (range_of(c.here, a0, a1) && range_of(c.reference, b0, b1)) {
      // Ranges that only touch share no onset: a "between" range is open below, and two
      // sweeps on one grid meet at an amplitude that one puts below the onset.
      if (a1 <= b0 || b1 <= a0)
        c.relation = ReferenceRelation::disjoint;
      else if (a0 >= b0 && a1 <= b1)
        c.relation = ReferenceRelation::inside;
      else if (a0 <= b0 && a1 >= b1)
        c.relation = ReferenceRelation::contains;
      else
        c.relation = ReferenceRelation::overlaps;
    }
    out.push_back(c);
  }
  return out;
}

}  // namespace shakedown::calibration
