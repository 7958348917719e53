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
#include "common/key_reference.hpp"
#include "common/number_format.hpp"
#include "common/toml_input.hpp"

namespace shakedown::calibration {

namespace {

namespace fs = std::filesystem;

using Reader = input::Table;

bool inside(double v, const input::Bounds& r) {
  return std::isfinite(v) && r.contains(v);
}

std::string resolve(const std::string& file, const std::string& directory) {
  fs::path p(file);
  if (p.is_relative() && !directory.empty()) p = fs::path(directory) / p;
  return p.lexically_normal().string();
}

/// What a fit file that omits [parameters.<name>] means, from the descriptor.
std::string omitted_text(const ParameterDescriptor& d) {
  if (d.backbone)
    return fmt::format("required with backbone \"{}\" (refused with the others)",
                       to_string(*d.backbone));
  if (d.omitted) return "fixed " + number_text(*d.omitted);
  return "required";
}

// ---- parse_fit_spec, table by table (in the order of the file's reference) ----------------

/// [fit] runs and validation: each file resolved against the fit file's folder and checked to
/// exist.
void read_run_lists(const Reader& fit, const std::string& directory, FitSpec& spec) {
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
}

/// [fit] surfaces, failure_surface, form and backbone: the shape of the model fitted.
void read_model_shape(const Reader& fit, FitSpec& spec) {
  spec.surfaces = static_cast<int>(fit.integer("surfaces", spec.surfaces, 1, 50));
  spec.failure_surface = fit.boolean("failure_surface", spec.failure_surface);
  spec.form = fit.choice("form", "stress", {"stress", "stress_ratio"}) == "stress"
                  ? plasticity::SurfaceForm::stress
                  : plasticity::SurfaceForm::stress_ratio;
  const std::string backbone =
      fit.choice("backbone", "geometric", {"geometric", "hyperbolic", "ramberg_osgood"});
  spec.backbone = backbone == "geometric"    ? Backbone::geometric
                  : backbone == "hyperbolic" ? Backbone::hyperbolic
                                             : Backbone::ramberg_osgood;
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
}

/// A parameter whose [parameters.<name>] the file omits: unused by the backbone, its
/// descriptor's value when omitted, else an error.
ParameterSpec omitted_parameter(const ParameterDescriptor& d, const FitSpec& spec,
                                const std::string& source) {
  ParameterSpec p;
  p.name = d.name;
  p.log_scale = d.log_by_default;
  if (d.backbone && *d.backbone != spec.backbone) {
    p.value = 0.0;  // unused by this backbone
  } else if (d.omitted) {
    p.value = *d.omitted;  // a term that is off, or its neutral value
  } else {
    throw Error(fmt::format(
        "{}: [parameters.{}] is missing{}: give value = … (fixed) or "
        "bounds = [lo, hi] (fitted)",
        source, d.name,
        d.backbone ? fmt::format(" (fit.backbone = \"{}\" needs it)", to_string(spec.backbone))
                   : ""));
  }
  return p;
}

/// bounds = [lower, upper] of a fitted parameter: finite, ordered, inside the parameter's
/// physical `range`, and positive on the log scale.
void read_bounds(const Reader& r, const toml::node& bounds, const input::Bounds& range,
                 ParameterSpec& p) {
  const toml::array* a = bounds.as_array();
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
    throw Error(fmt::format("{} = [{}, {}] must be finite with lower < upper", r.where("bounds"),
                            p.lower, p.upper));
  if (!inside(p.lower, range) || !inside(p.upper, range))
    throw Error(fmt::format("{} = [{}, {}] is out of range: allowed {} (the physical range of {})",
                            r.where("bounds"), p.lower, p.upper, input::range_text(range), p.name));
  if (p.log_scale && !(p.lower > 0.0))
    throw Error(
        fmt::format("{} = [{}, {}] needs lower > 0 on the log scale (scale = "
                    "\"linear\" allows 0)",
                    r.where("bounds"), p.lower, p.upper));
}

/// A [parameters.<name>] table the file gives: fitted within bounds (from a start, or the
/// bounds' centre in the chosen scale), or fixed at its value.
ParameterSpec given_parameter(const ParameterDescriptor& d, const toml::table& t,
                              const FitSpec& spec, const std::vector<input::KeyDoc>& keys) {
  const std::string& source = spec.source;
  ParameterSpec p;
  p.name = d.name;
  p.log_scale = d.log_by_default;
  const std::string table_name = "parameters." + p.name;
  const Reader r(&t, table_name, source, input::key_names(keys, "parameters.<name>"));
  const input::Bounds range = d.bounds(spec.form);
  const std::optional<double> value = r.number("value");
  const toml::node* bounds = r.node("bounds");
  const std::string scale = r.choice("scale", p.log_scale ? "log" : "linear", {"log", "linear"});
  p.log_scale = scale == "log";
  p.fitted = r.boolean("fit", bounds != nullptr);
  if (bounds) read_bounds(r, *bounds, range, p);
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
                      input::position(t, source), table_name));
    if (!inside(*value, range))
      input::throw_out_of_range(input::position(*r.node("value"), source), r.full_name("value"),
                                number_text(*value), range);
    p.value = *value;
  }
  return p;
}

/// [parameters.<name>]: what each may be, and what its absence means, from the descriptor
/// table; at least one must be fitted.
void read_parameters(const Reader& top, const std::vector<input::KeyDoc>& keys, FitSpec& spec) {
  const std::string& source = spec.source;
  const Reader parameters(top.table("parameters"), "parameters", source, parameter_names());
  for (const ParameterDescriptor& d : parameter_table()) {
    const toml::table* t = parameters.table(d.name);
    if (t && d.backbone && *d.backbone != spec.backbone)
      throw Error(fmt::format(
          "{}: [parameters.{}] is not used by fit.backbone = \"{}\" (its radii and moduli come "
          "from the backbone's own parameters): remove it",
          input::position(*t, source), d.name, to_string(spec.backbone)));
    spec.parameters.push_back(t ? given_parameter(d, *t, spec, keys)
                                : omitted_parameter(d, spec, source));
  }
  bool any_fitted = false;
  for (const ParameterSpec& p : spec.parameters) any_fitted = any_fitted || p.fitted;
  if (!any_fitted)
    throw Error(
        fmt::format("{}: no parameter is fitted: give at least one [parameters.<name>] "
                    "bounds = [lo, hi]",
                    source));
}

/// [misfit] and [misfit.weights]: what is compared, and how much each measure weighs.
void read_misfit(const Reader& top, const std::vector<input::KeyDoc>& keys, FitSpec& spec) {
  const std::string& source = spec.source;
  const Reader misfit(top.table("misfit"), "misfit", source, input::key_names(keys, "misfit"));
  {
    const Reader w(misfit.table("weights"), "misfit.weights", source,
                   input::key_names(keys, "misfit.weights"));
    spec.weight_gamma = w.number("gamma", spec.weight_gamma, input::at_least(0.0));
    spec.weight_dgamma_dN = w.number("dgamma_dN", spec.weight_dgamma_dN, input::at_least(0.0));
    spec.weight_resilient_strain =
        w.number("resilient_strain", spec.weight_resilient_strain, input::at_least(0.0));
    spec.weight_loop_dissipation =
        w.number("loop_dissipation", spec.weight_loop_dissipation, input::at_least(0.0));
    spec.weight_eps_v = w.number("eps_v", spec.weight_eps_v, input::at_least(0.0));
    spec.weight_loops = w.number("loops", spec.weight_loops, input::at_least(0.0));
    spec.weight_tail_rate = w.number("tail_rate", spec.weight_tail_rate, input::at_least(0.0));
    spec.weight_collapse = w.number("collapse", spec.weight_collapse, input::at_least(0.0));
    if (spec.weight_gamma + spec.weight_dgamma_dN + spec.weight_resilient_strain +
            spec.weight_loop_dissipation + spec.weight_eps_v + spec.weight_loops +
            spec.weight_tail_rate + spec.weight_collapse <=
        0.0)
      throw Error(
          fmt::format("{}: misfit.weights are all 0: at least one measure must be "
                      "compared",
                      source));
  }
  spec.loop_every = static_cast<int>(misfit.integer("loop_every", spec.loop_every, 1, 1000000));
  spec.first_cycle = static_cast<int>(misfit.integer("first_cycle", spec.first_cycle, 1, 1000000));
  spec.floor_fraction =
      misfit.number("floor_fraction", spec.floor_fraction, input::closed(0.0, 1.0));
  spec.infeasible_misfit =
      misfit.number("infeasible_misfit", spec.infeasible_misfit, input::above(0.0));
  spec.centre = misfit.choice("centre", "mean", {"mean", "median"}) == "median"
                    ? EnsembleCentre::median
                    : EnsembleCentre::mean;
}

/// [optimizer]: the NLopt stages and their budget.
void read_optimizer(const Reader& top, const std::vector<input::KeyDoc>& keys, FitSpec& spec) {
  const Reader opt(top.table("optimizer"), "optimizer", spec.source,
                   input::key_names(keys, "optimizer"));
  spec.global_algorithm = opt.text("global", spec.global_algorithm);
  check_algorithm_name(spec.global_algorithm, opt.where("global"));
  spec.local_algorithm = opt.text("local", spec.local_algorithm);
  check_algorithm_name(spec.local_algorithm, opt.where("local"));
  if (spec.global_algorithm == "none" && spec.local_algorithm == "none")
    throw Error(
        fmt::format("{}: optimizer.global and optimizer.local are both \"none\"", spec.source));
  spec.seed = static_cast<unsigned>(opt.integer("seed", spec.seed, 0, 4294967295LL));
  spec.max_evaluations =
      static_cast<int>(opt.integer("max_evaluations", spec.max_evaluations, 1, 100000000));
  spec.max_seconds = opt.number("max_seconds", spec.max_seconds, input::above(0.0).in("[s]"));
  spec.relative_tolerance = opt.number("relative_tolerance", spec.relative_tolerance,
                                       input::Bounds{0.0, 1.0, true, true, {}, {}});
  spec.global_fraction =
      opt.number("global_fraction", spec.global_fraction, input::closed(0.0, 1.0));
  spec.threads = static_cast<int>(opt.integer("threads", spec.threads, 0, 1024));
}

/// [integration]: the model's integrator and its tolerances.
void read_integration(const Reader& top, const std::vector<input::KeyDoc>& keys, FitSpec& spec) {
  const Reader integration(top.table("integration"), "integration", spec.source,
                           input::key_names(keys, "integration"));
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
      integration.number("rtol", spec.integration.relative_tolerance, input::closed(1e-12, 1e-2));
  spec.integration.collapse_strain = integration.number(
      "collapse_strain", spec.integration.collapse_strain, input::above_up_to(0.0, 1e6));
}

}  // namespace

std::vector<input::KeyDoc> fit_file_keys() {
  const FitSpec d;  // the defaults parse_fit_spec falls back to
  std::vector<input::KeyDoc> keys = {
      {"fit", "runs", "array of strings", "required", "≥ 1 existing file, relative to the fit file",
       "the DEM run files fitted"},
      {"fit", "validation", "array of strings", "[]", "existing files, relative to the fit file",
       "DEM run files judged, not fitted"},
      {"fit", "surfaces", "integer", std::to_string(d.surfaces), "1 … 50",
       "n, the model's surfaces"},
      {"fit", "failure_surface", "boolean", d.failure_surface ? "true" : "false", "true, false",
       "H_n = 0: surface n is the failure surface"},
      {"fit", "form", "string", "\"stress\"", "\"stress\", \"stress_ratio\"",
       "the model's form: x = q, or x = q/p (radii < 1)"},
      {"fit", "backbone", "string", "\"" + to_string(d.backbone) + "\"",
       "\"geometric\", \"hyperbolic\", \"ramberg_osgood\" (the last two: form = \"stress\", "
       "surfaces ≥ 2)",
       "how the radii and moduli are generated: geometric radii and moduli, or the surfaces "
       "interpolating an analytic curve τ(γ) (docs/calibration.md §4)"},
  };
  // One row per parameter, from the descriptor table the parser reads.
  for (const ParameterDescriptor& p : parameter_table()) {
    std::string allowed = input::range_text(p.bounds(plasticity::SurfaceForm::stress));
    if (p.id == Parameter::radius_min || p.id == Parameter::radius_max)
      allowed += "; < 1 in the stress_ratio form";
    keys.push_back({"parameters", p.name, "table", omitted_text(p), allowed,
                    fmt::format("{} [{}]; default scale {}", p.meaning, p.unit,
                                p.log_by_default ? "log" : "linear")});
  }
  const std::vector<input::KeyDoc> rest = {
      {"parameters.<name>", "value", "number",
       "required when fixed; fitted: the centre of the bounds",
       "the parameter's range (row above); inside the bounds when fitted",
       "the fixed value; with bounds, the start (the centre in the chosen scale if absent)"},
      {"parameters.<name>", "bounds", "array of 2 numbers", "none: fixed",
       "finite, lower < upper, within the parameter's range; lower > 0 on the log scale",
       "fit the parameter within [lower, upper]"},
      {"parameters.<name>", "scale", "string", "the parameter's default scale",
       "\"log\", \"linear\"", "the scale the optimiser's unit cube maps to"},
      {"parameters.<name>", "fit", "boolean", "true when bounds are given",
       "true, false; true needs bounds", "whether the parameter is fitted"},
      {"misfit", "weights", "table", "", "",
       "w_m of each measure ([misfit.weights]); at least one > 0"},
      {"misfit", "loop_every", "integer", std::to_string(d.loop_every), "1 … 1000000",
       "every loop_every-th cycle from first_cycle is compared point by point when "
       "weights.loops > 0"},
      {"misfit", "first_cycle", "integer", std::to_string(d.first_cycle), "1 … 1000000",
       "cycles before it are not compared"},
      {"misfit", "floor_fraction", "number", number_text(d.floor_fraction), "0 … 1",
       "a single run's scale is floored at this fraction of the largest over the set"},
      {"misfit", "infeasible_misfit", "number", number_text(d.infeasible_misfit), "> 0",
       "the misfit of parameters where the model fails or collapses and the DEM did not"},
      {"misfit", "centre", "string", "\"" + to_string(d.centre) + "\"", "\"mean\", \"median\"",
       "what an ensemble's data are: the samples' mean, or their median cycle by cycle"},
      {"misfit.weights", "gamma", "number", number_text(d.weight_gamma), "≥ 0", "weight of γ_N"},
      {"misfit.weights", "dgamma_dN", "number", number_text(d.weight_dgamma_dN), "≥ 0",
       "weight of the ratcheting rate dγ/dN cycle by cycle (tail_rate compares the rate with "
       "its error instead)"},
      {"misfit.weights", "resilient_strain", "number", number_text(d.weight_resilient_strain),
       "≥ 0", "weight of the resilient strain"},
      {"misfit.weights", "loop_dissipation", "number", number_text(d.weight_loop_dissipation),
       "≥ 0", "weight of the loop dissipation"},
      {"misfit.weights", "eps_v", "number", number_text(d.weight_eps_v), "≥ 0", "weight of ε_v"},
      {"misfit.weights", "loops", "number", number_text(d.weight_loops), "≥ 0",
       "weight of the loops point by point: γ(t) − γ at the cycle's start at the DEM's history "
       "samples"},
      {"misfit.weights", "tail_rate", "number", number_text(d.weight_tail_rate), "≥ 0",
       "weight of the tail rate: the least-squares slope of γ_N over the last third of the "
       "cycles, one residual per group, an ensemble's scaled by the standard error of its "
       "centre"},
      {"misfit.weights", "collapse", "number", number_text(d.weight_collapse), "≥ 0",
       "weight of a DEM collapse: where the DEM run collapsed in cycle N_c, log10 of how far "
       "the model's strain at the end of N_c falls short of the DEM's at the collapse, one "
       "residual per group"},
      {"optimizer", "global", "string", "\"" + d.global_algorithm + "\"",
       "any NLopt algorithm name, or \"none\"", "the global stage"},
      {"optimizer", "local", "string", "\"" + d.local_algorithm + "\"",
       "any NLopt algorithm name, or \"none\"",
       "the polish from the global best; MLSL and AUGLAG variants get it (LN_BOBYQA if it is "
       "\"none\" or not local) as their subsidiary optimiser; gradient-based ones get forward "
       "differences"},
      {"optimizer", "seed", "integer", std::to_string(d.seed), "0 … 4294967295",
       "nlopt::srand seed: the same seed gives the same fit"},
      {"optimizer", "max_evaluations", "integer", std::to_string(d.max_evaluations),
       "1 … 100000000", "evaluations over both stages and the start point"},
      {"optimizer", "global_fraction", "number", number_text(d.global_fraction), "0 … 1",
       "the global stage's share of max_evaluations (all when local = \"none\", none when "
       "global = \"none\")"},
      {"optimizer", "max_seconds", "number", number_text(d.max_seconds), "> 0",
       "wall time over both stages [s]"},
      {"optimizer", "relative_tolerance", "number", number_text(d.relative_tolerance),
       "0 … 1, both excluded", "ftol_rel and xtol_rel of the local stage"},
      {"optimizer", "threads", "integer", std::to_string(d.threads), "0 … 1024",
       "groups of runs evaluated at a time; 0: the cores the process may use; the fit is "
       "bit-identical for any value"},
      {"integration", "integrator", "string", "\"auto\"",
       "\"auto\", \"exact\", \"cvode-bdf\", \"cvode-adams\"",
       "the model's integrator; auto: exact where it applies, else cvode-bdf"},
      {"integration", "rtol", "number", number_text(d.integration.relative_tolerance),
       "1e-12 … 0.01", "CVODE relative tolerance"},
      {"integration", "collapse_strain", "number", number_text(d.integration.collapse_strain),
       "0 … 1000000 (0 excluded)", "|γ| or |ε_v| beyond it ends a model run as collapse"},
  };
  keys.insert(keys.end(), rest.begin(), rest.end());
  return keys;
}

FitSpec load_fit_spec(const std::string& path, const std::vector<std::string>& overrides) {
  std::ifstream in(path);
  if (!in) throw Error(fmt::format("{}: cannot open the fit file", path));
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_fit_spec(ss.str(), path, fs::path(path).parent_path().string(), overrides);
}

FitSpec parse_fit_spec(const std::string& text, const std::string& source,
                       const std::string& directory, const std::vector<std::string>& overrides) {
  toml::table root = input::parse_toml(text, source);
  const std::vector<input::KeyDoc> keys = fit_file_keys();
  input::apply_overrides(
      root, overrides, source,
      input::override_schema(keys, "fit", "optimizer.max_evaluations=200 or fit.form=stress"));
  const Reader top(&root, "fit file", source, input::top_level_tables(keys));
  FitSpec spec;
  spec.source = source;
  const toml::table* fit_table = top.table("fit");
  if (!fit_table) throw Error(fmt::format("{}: the [fit] table (runs = [...]) is missing", source));
  const Reader fit(fit_table, "fit", source, input::key_names(keys, "fit"));
  read_run_lists(fit, directory, spec);
  read_model_shape(fit, spec);
  read_parameters(top, keys, spec);
  read_misfit(top, keys, spec);
  read_optimizer(top, keys, spec);
  read_integration(top, keys, spec);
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
                    "`shakedown fit` or `calibrate`",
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
