#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <set>
#include <sstream>

#include "calibration/fit.hpp"
#include "common/error.hpp"
#include "plasticity/toml_input.hpp"

namespace shakedown::calibration {

namespace {

namespace fs = std::filesystem;

/// Strict reader of one table: every key must be asked for, types are checked, and a
/// value's location is kept for range messages.
class Reader {
 public:
  Reader(const toml::table* table, std::string name, std::string source,
         std::vector<std::string> allowed)
      : table_(table),
        name_(std::move(name)),
        source_(std::move(source)),
        allowed_(std::move(allowed)) {
    if (!table_) return;
    for (const auto& [key, node] : *table_) {
      const std::string k(key.str());
      if (std::find(allowed_.begin(), allowed_.end(), k) == allowed_.end())
        throw Error(fmt::format("{}: unknown key {}.{} (allowed: {})",
                                plasticity::toml_position(node, source_), name_, k,
                                fmt::join(allowed_, ", ")));
    }
  }

  [[nodiscard]] const toml::node* get(const std::string& key) const {
    return table_ ? table_->get(key) : nullptr;
  }
  /// "file:line:col: table.key" for messages.
  [[nodiscard]] std::string where(const std::string& key) const {
    const toml::node* node = get(key);
    return fmt::format("{}: {}.{}", node ? plasticity::toml_position(*node, source_) : source_,
                       name_, key);
  }

  std::optional<double> number(const std::string& key) const {
    const toml::node* node = get(key);
    if (!node) return std::nullopt;
    if (auto v = node->value<double>()) return *v;
    throw Error(fmt::format("{} must be a number", where(key)));
  }
  /// A number in [lo, hi] (the message states the range).
  double number(const std::string& key, double fallback, double lo, double hi, bool open_lo = false,
                bool open_hi = false) const {
    const double v = number(key).value_or(fallback);
    const bool ok =
        std::isfinite(v) && (open_lo ? v > lo : v >= lo) && (open_hi ? v < hi : v <= hi);
    if (!ok)
      throw Error(fmt::format("{} = {} must be in {}{}, {}{}", where(key), v, open_lo ? "(" : "[",
                              lo, hi, open_hi ? ")" : "]"));
    return v;
  }
  long long integer(const std::string& key, long long fallback, long long lo, long long hi) const {
    const toml::node* node = get(key);
    long long v = fallback;
    if (node) {
      auto i = node->value_exact<int64_t>();
      if (!i) throw Error(fmt::format("{} must be an integer", where(key)));
      v = *i;
    }
    if (v < lo || v > hi)
      throw Error(fmt::format("{} = {} must be an integer in [{}, {}]", where(key), v, lo, hi));
    return v;
  }
  bool boolean(const std::string& key, bool fallback) const {
    const toml::node* node = get(key);
    if (!node) return fallback;
    if (auto v = node->value_exact<bool>()) return *v;
    throw Error(fmt::format("{} must be true or false", where(key)));
  }
  std::string text(const std::string& key, const std::string& fallback) const {
    const toml::node* node = get(key);
    if (!node) return fallback;
    if (auto v = node->value_exact<std::string>()) return *v;
    throw Error(fmt::format("{} must be a string", where(key)));
  }
  std::vector<std::string> texts(const std::string& key) const {
    std::vector<std::string> out;
    const toml::node* node = get(key);
    if (!node) return out;
    const toml::array* array = node->as_array();
    if (!array) throw Error(fmt::format("{} must be an array of strings", where(key)));
    for (const toml::node& item : *array) {
      auto v = item.value_exact<std::string>();
      if (!v)
        throw Error(fmt::format("{}: {}.{} must contain only strings",
                                plasticity::toml_position(item, source_), name_, key));
      out.push_back(*v);
    }
    return out;
  }
  [[nodiscard]] const toml::table* table(const std::string& key) const {
    const toml::node* node = get(key);
    if (!node) return nullptr;
    if (const toml::table* t = node->as_table()) return t;
    throw Error(fmt::format("{} must be a table", where(key)));
  }
  [[nodiscard]] const std::string& source() const { return source_; }

 private:
  const toml::table* table_;
  std::string name_, source_;
  std::vector<std::string> allowed_;
};

/// The parameters only one backbone uses (required by it, refused by the others).
bool backbone_parameter(const std::string& name, Backbone backbone) {
  switch (backbone) {
    case Backbone::geometric:
      return name == "modulus_max" || name == "modulus_min";
    case Backbone::hyperbolic:
      return name == "reference_strain";
    case Backbone::ramberg_osgood:
      return name == "ro_alpha" || name == "ro_exponent";
  }
  return false;
}
bool any_backbone_parameter(const std::string& name) {
  return backbone_parameter(name, Backbone::geometric) ||
         backbone_parameter(name, Backbone::hyperbolic) ||
         backbone_parameter(name, Backbone::ramberg_osgood);
}

/// Parameters whose 0 means "off": they default to a fixed 0 when the fit file omits them.
bool off_at_zero(const std::string& name) {
  return name == "recall" || name == "dilatancy_rate" || name == "viscosity" ||
         name == "recall_fading_strain" || name == "recall_fading_floor" ||
         name == "densification_hardening";
}

bool log_by_default(const std::string& name) {
  return name != "recall" && name != "dilatancy_rate" && name != "dilatancy_ratio" &&
         name != "recall_fading_floor" && name != "densification_hardening" &&
         name != "ro_exponent";
}

/// The physical range of a parameter: lower limit (inclusive or not), upper limit.
struct Range {
  double lo, hi;
  bool open_lo, open_hi;
};
Range physical_range(const std::string& name, plasticity::SurfaceForm form) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  if (name == "recall_fading_floor") return {0.0, 1.0, false, false};
  if (name == "ro_exponent") return {1.0, inf, true, true};
  if (off_at_zero(name)) return {0.0, inf, false, true};
  if ((name == "radius_min" || name == "radius_max") &&
      form == plasticity::SurfaceForm::stress_ratio)
    return {0.0, 1.0, true, true};
  return {0.0, inf, true, true};
}
bool inside(double v, const Range& r) {
  return std::isfinite(v) && (r.open_lo ? v > r.lo : v >= r.lo) &&
         (r.open_hi ? v < r.hi : v <= r.hi);
}
std::string describe(const Range& r) {
  return fmt::format("{}{}, {}{}", r.open_lo ? "(" : "[", r.lo, r.hi, r.open_hi ? ")" : "]");
}

std::string resolve(const std::string& file, const std::string& directory) {
  fs::path p(file);
  if (p.is_relative() && !directory.empty()) p = fs::path(directory) / p;
  return p.lexically_normal().string();
}

}  // namespace

FitSpec load_fit_spec(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(fmt::format("{}: cannot open the fit file", path));
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_fit_spec(ss.str(), path, fs::path(path).parent_path().string());
}

FitSpec parse_fit_spec(const std::string& text, const std::string& source,
                       const std::string& directory) {
  const toml::table root = plasticity::parse_toml(text, source);
  const Reader top(&root, "fit file", source,
                   {"fit", "parameters", "misfit", "optimizer", "integration"});
  FitSpec spec;
  spec.source = source;

  // [fit]
  const toml::table* fit_table = top.table("fit");
  if (!fit_table) throw Error(fmt::format("{}: the [fit] table (runs = [...]) is missing", source));
  const Reader fit(fit_table, "fit", source,
                   {"runs", "validation", "surfaces", "failure_surface", "form", "backbone"});
  for (const char* key : {"runs", "validation"}) {
    std::vector<std::string>& out =
        std::string(key) == "runs" ? spec.fit_runs : spec.validation_runs;
    for (const std::string& f : fit.texts(key)) {
      const std::string resolved = resolve(f, directory);
      // The error_code form: a name too long for the file system is bad input, not a
      // filesystem_error escaping the parser (found by fuzz/fuzz_fit_file).
      std::error_code error;
      if (!fs::exists(resolved, error))
        throw Error(fmt::format("{} names \"{}\": no such file ({}{}{})", fit.where(key), f,
                                resolved, error ? ": " : "", error ? error.message() : ""));
      out.push_back(resolved);
    }
  }
  if (spec.fit_runs.empty())
    throw Error(fmt::format("{} must name at least one DEM run file", fit.where("runs")));
  spec.surfaces = static_cast<int>(fit.integer("surfaces", spec.surfaces, 1, 50));
  spec.failure_surface = fit.boolean("failure_surface", spec.failure_surface);
  const std::string form = fit.text("form", "stress");
  if (form == "stress")
    spec.form = plasticity::SurfaceForm::stress;
  else if (form == "stress_ratio")
    spec.form = plasticity::SurfaceForm::stress_ratio;
  else
    throw Error(
        fmt::format("{} = \"{}\" must be \"stress\" or \"stress_ratio\"", fit.where("form"), form));
  const std::string backbone = fit.text("backbone", "geometric");
  if (backbone == "geometric")
    spec.backbone = Backbone::geometric;
  else if (backbone == "hyperbolic")
    spec.backbone = Backbone::hyperbolic;
  else if (backbone == "ramberg_osgood")
    spec.backbone = Backbone::ramberg_osgood;
  else
    throw Error(
        fmt::format("{} = \"{}\" must be \"geometric\", \"hyperbolic\" or \"ramberg_osgood\"",
                    fit.where("backbone"), backbone));
  if (spec.backbone != Backbone::geometric) {
    // The analytic backbones are curves q(γ) at the elastic G; in the ratio form the
    // surfaces live on η = q/p while G stays on q.
    if (spec.form != plasticity::SurfaceForm::stress)
      throw Error(
          fmt::format("{} = \"{}\" needs form = \"stress\"", fit.where("backbone"), backbone));
    if (spec.surfaces < 2)
      throw Error(fmt::format("{} = \"{}\" needs surfaces ≥ 2 (fit.surfaces = {})",
                              fit.where("backbone"), backbone, spec.surfaces));
  }

  // [parameters.<name>]
  const Reader parameters(top.table("parameters"), "parameters", source, kParameterNames);
  for (const std::string& name : kParameterNames) {
    ParameterSpec p;
    p.name = name;
    p.log_scale = log_by_default(name);
    const std::string table_name = "parameters." + name;
    const toml::table* t = parameters.table(name);
    if (t && any_backbone_parameter(name) && !backbone_parameter(name, spec.backbone))
      throw Error(fmt::format(
          "{}: [parameters.{}] is not used by fit.backbone = \"{}\" (its radii and moduli come "
          "from the backbone's own parameters): remove it",
          plasticity::toml_position(*t, source), name, to_string(spec.backbone)));
    if (!t) {
      if (any_backbone_parameter(name) && !backbone_parameter(name, spec.backbone)) {
        p.value = 0.0;  // unused by this backbone
      } else if (off_at_zero(name)) {
        p.value = 0.0;
      } else if (name == "dilatancy_ratio") {
        p.value = 1.0;
      } else {
        throw Error(fmt::format(
            "{}: [parameters.{}] is missing{}: give value = … (fixed) or "
            "bounds = [lo, hi] (fitted)",
            source, name,
            backbone_parameter(name, spec.backbone)
                ? fmt::format(" (fit.backbone = \"{}\" needs it)", to_string(spec.backbone))
                : ""));
      }
      spec.parameters.push_back(p);
      continue;
    }
    const Reader r(t, table_name, source, {"value", "bounds", "scale", "fit"});
    const Range range = physical_range(name, spec.form);
    const std::optional<double> value = r.number("value");
    const toml::node* bounds = r.get("bounds");
    const std::string scale = r.text("scale", p.log_scale ? "log" : "linear");
    if (scale != "log" && scale != "linear")
      throw Error(
          fmt::format("{} = \"{}\" must be \"log\" or \"linear\"", r.where("scale"), scale));
    p.log_scale = scale == "log";
    p.fitted = r.boolean("fit", bounds != nullptr);
    if (bounds) {
      const toml::array* a = bounds->as_array();
      std::optional<double> lo, hi;
      if (a && a->size() == 2) {
        lo = (*a)[0].value<double>();
        hi = (*a)[1].value<double>();
      }
      if (!lo || !hi)
        throw Error(
            fmt::format("{} must be an array of two numbers [lower, upper]", r.where("bounds")));
      p.lower = *lo;
      p.upper = *hi;
      if (!(std::isfinite(p.lower) && std::isfinite(p.upper) && p.lower < p.upper))
        throw Error(fmt::format("{} = [{}, {}] must be finite with lower < upper",
                                r.where("bounds"), p.lower, p.upper));
      if (!inside(p.lower, range) || !inside(p.upper, range))
        throw Error(fmt::format("{} = [{}, {}] must lie in {} (the physical range of {})",
                                r.where("bounds"), p.lower, p.upper, describe(range), name));
      if (p.log_scale && !(p.lower > 0.0))
        throw Error(
            fmt::format("{} = [{}, {}] needs lower > 0 on the log scale (scale = "
                        "\"linear\" allows 0)",
                        r.where("bounds"), p.lower, p.upper));
    }
    if (p.fitted) {
      if (!bounds)
        throw Error(fmt::format("{} = true needs bounds = [lower, upper]", r.where("fit")));
      if (value) {
        if (!(*value >= p.lower && *value <= p.upper))
          throw Error(fmt::format("{} = {} (the start) must be inside bounds [{}, {}]",
                                  r.where("value"), *value, p.lower, p.upper));
        p.value = *value;
        p.has_start = true;
      } else {
        p.value = p.log_scale ? std::sqrt(p.lower * p.upper) : 0.5 * (p.lower + p.upper);
      }
    } else {
      if (!value)
        throw Error(
            fmt::format("{}: {} is fixed and needs value = … (or bounds = [lo, hi] "
                        "to fit it)",
                        plasticity::toml_position(*t, source), table_name));
      if (!inside(*value, range))
        throw Error(
            fmt::format("{} = {} must be in {}", r.where("value"), *value, describe(range)));
      p.value = *value;
    }
    spec.parameters.push_back(p);
  }
  bool any_fitted = false;
  for (const ParameterSpec& p : spec.parameters) any_fitted = any_fitted || p.fitted;
  if (!any_fitted)
    throw Error(
        fmt::format("{}: no parameter is fitted: give at least one [parameters.<name>] "
                    "bounds = [lo, hi]",
                    source));

  // [misfit]
  const Reader misfit(
      top.table("misfit"), "misfit", source,
      {"weights", "loop_every", "first_cycle", "floor_fraction", "infeasible_misfit"});
  {
    const Reader w(misfit.table("weights"), "misfit.weights", source, measure_names());
    const double inf = std::numeric_limits<double>::infinity();
    spec.weight_gamma = w.number("gamma", spec.weight_gamma, 0.0, inf, false, true);
    spec.weight_dgamma_dN = w.number("dgamma_dN", spec.weight_dgamma_dN, 0.0, inf, false, true);
    spec.weight_resilient_strain =
        w.number("resilient_strain", spec.weight_resilient_strain, 0.0, inf, false, true);
    spec.weight_loop_dissipation =
        w.number("loop_dissipation", spec.weight_loop_dissipation, 0.0, inf, false, true);
    spec.weight_eps_v = w.number("eps_v", spec.weight_eps_v, 0.0, inf, false, true);
    spec.weight_loops = w.number("loops", spec.weight_loops, 0.0, inf, false, true);
    if (spec.weight_gamma + spec.weight_dgamma_dN + spec.weight_resilient_strain +
            spec.weight_loop_dissipation + spec.weight_eps_v + spec.weight_loops <=
        0.0)
      throw Error(
          fmt::format("{}: misfit.weights are all 0: at least one measure must be "
                      "compared",
                      source));
  }
  spec.loop_every = static_cast<int>(misfit.integer("loop_every", spec.loop_every, 1, 1000000));
  spec.first_cycle = static_cast<int>(misfit.integer("first_cycle", spec.first_cycle, 1, 1000000));
  spec.floor_fraction = misfit.number("floor_fraction", spec.floor_fraction, 0.0, 1.0);
  spec.infeasible_misfit = misfit.number("infeasible_misfit", spec.infeasible_misfit, 0.0,
                                         std::numeric_limits<double>::max(), true, false);

  // [optimizer]
  const Reader opt(top.table("optimizer"), "optimizer", source,
                   {"global", "local", "seed", "max_evaluations", "max_seconds",
                    "relative_tolerance", "global_fraction", "threads"});
  spec.global_algorithm = opt.text("global", spec.global_algorithm);
  check_algorithm_name(spec.global_algorithm, opt.where("global"));
  spec.local_algorithm = opt.text("local", spec.local_algorithm);
  check_algorithm_name(spec.local_algorithm, opt.where("local"));
  if (spec.global_algorithm == "none" && spec.local_algorithm == "none")
    throw Error(fmt::format("{}: optimizer.global and optimizer.local are both \"none\"", source));
  spec.seed = static_cast<unsigned>(opt.integer("seed", spec.seed, 0, 4294967295LL));
  spec.max_evaluations =
      static_cast<int>(opt.integer("max_evaluations", spec.max_evaluations, 1, 100000000));
  spec.max_seconds = opt.number("max_seconds", spec.max_seconds, 0.0,
                                std::numeric_limits<double>::max(), true, false);
  spec.relative_tolerance =
      opt.number("relative_tolerance", spec.relative_tolerance, 0.0, 1.0, true, true);
  spec.global_fraction = opt.number("global_fraction", spec.global_fraction, 0.0, 1.0);
  spec.threads = static_cast<int>(opt.integer("threads", spec.threads, 0, 1024));

  // [integration]
  const Reader integration(top.table("integration"), "integration", source,
                           {"integrator", "rtol", "collapse_strain"});
  const std::string integrator = integration.text("integrator", "auto");
  spec.auto_integrator = integrator == "auto";
  if (!spec.auto_integrator) {
    try {
      spec.integration.integrator = plasticity::parse_integrator(integrator);
    } catch (const Error& e) {
      throw Error(fmt::format("{}: {} (or \"auto\")", integration.where("integrator"), e.what()));
    }
  }
  spec.integration.relative_tolerance =
      integration.number("rtol", spec.integration.relative_tolerance, 1e-12, 1e-2);
  spec.integration.collapse_strain = integration.number(
      "collapse_strain", spec.integration.collapse_strain, 0.0, 1e6, true, false);
  return spec;
}

void start_from_report(FitSpec& spec, const std::string& report) {
  const std::string file =
      fs::is_directory(report) ? (fs::path(report) / "report.json").string() : report;
  std::ifstream in(file);
  if (!in)
    throw Error(
        fmt::format("--start-from {}: cannot read {} (give a report folder of "
                    "`shakedown fit` or its report.json)",
                    report, file));
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("{}: not a report.json ({})", file, e.what()));
  }
  const auto fit = j.find("fit");
  if (fit == j.end() || !fit->is_object() || !fit->contains("parameters") ||
      !(*fit)["parameters"].is_array())
    throw Error(
        fmt::format("{}: holds no fit (no fit.parameters): start from the report of a "
                    "`shakedown fit` or `demo`",
                    file));
  for (ParameterSpec& p : spec.parameters) {
    if (!p.fitted) continue;
    const nlohmann::json* value = nullptr;
    for (const auto& entry : (*fit)["parameters"])
      if (entry.is_object() && entry.value("name", std::string()) == p.name &&
          entry.contains("value"))
        value = &entry["value"];
    if (value == nullptr || !value->is_number())
      throw Error(fmt::format("{}: fit.parameters has no value for {}, which {} fits", file, p.name,
                              spec.source));
    const double v = value->get<double>();
    if (!std::isfinite(v) || v < p.lower || v > p.upper)
      throw Error(
          fmt::format("{}: {} = {:g} is outside the bounds [{:g}, {:g}] of {}; widen "
                      "them or start afresh",
                      file, p.name, v, p.lower, p.upper, spec.source));
    p.value = v;
    p.has_start = true;
  }
}

}  // namespace shakedown::calibration
