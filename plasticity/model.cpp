#include "plasticity/model.hpp"

#include <fmt/format.h>

#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <numeric>
#include <set>
#include <sstream>

#include "common/error.hpp"
#include "common/key_reference.hpp"
#include "common/number_format.hpp"
#include "common/toml_input.hpp"

namespace shakedown::plasticity {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::string form_name(SurfaceForm form) {
  return form == SurfaceForm::stress ? "stress" : "stress_ratio";
}

}  // namespace

bool ModelParameters::has_recall() const noexcept {
  return std::any_of(surfaces.begin(), surfaces.end(),
                     [](const Surface& s) { return s.recall != 0.0; });
}

void validate(const ModelParameters& m, const std::string& where) {
  auto fail = [&](const std::string& what) { throw Error(fmt::format("{}: {}", where, what)); };
  const int n = m.size();
  if (n < 1 || n > 1000)
    fail(fmt::format("the model needs 1 to 1000 surfaces (surfaces.radius has {})", n));
  const auto& e = m.elasticity;
  if (!(std::isfinite(e.shear_modulus) && e.shear_modulus > 0.0))
    fail(fmt::format("elasticity.shear_modulus = {} must be finite and > 0", e.shear_modulus));
  if (!(std::isfinite(e.bulk_modulus) && e.bulk_modulus > 0.0))
    fail(fmt::format("elasticity.bulk_modulus = {} must be finite and > 0", e.bulk_modulus));
  if (!(std::isfinite(e.reference_pressure) && e.reference_pressure > 0.0))
    fail(fmt::format("elasticity.reference_pressure = {} must be finite and > 0",
                     e.reference_pressure));
  if (!(e.exponent >= 0.0 && e.exponent <= 1.0))
    fail(fmt::format("elasticity.exponent = {} must be in [0, 1]", e.exponent));
  for (int k = 0; k < n; ++k) {
    const Surface& s = m.surfaces[k];
    if (!(std::isfinite(s.radius) && s.radius > 0.0))
      fail(fmt::format("surfaces.radius[{}] = {} must be finite and > 0", k, s.radius));
    if (k > 0 && !(s.radius > m.surfaces[k - 1].radius))
      fail(
          fmt::format("surfaces.radius must increase strictly (nested surfaces): radius[{}] = "
                      "{} is not above radius[{}] = {}",
                      k, s.radius, k - 1, m.surfaces[k - 1].radius));
    if (!(std::isfinite(s.modulus) && s.modulus >= 0.0))
      fail(fmt::format("surfaces.modulus[{}] = {} must be finite and >= 0", k, s.modulus));
    if (k > 0 && !(s.modulus < m.surfaces[k - 1].modulus))
      fail(
          fmt::format("surfaces.modulus must decrease strictly outward: modulus[{}] = {} is not "
                      "below modulus[{}] = {}",
                      k, s.modulus, k - 1, m.surfaces[k - 1].modulus));
    if (!(std::isfinite(s.recall) && s.recall >= 0.0))
      fail(fmt::format("surfaces.recall[{}] = {} must be finite and >= 0", k, s.recall));
    if (s.modulus == 0.0 && s.recall != 0.0)
      fail(fmt::format("surfaces.recall[{}] = {} must be 0 on a failure surface (modulus 0)", k,
                       s.recall));
    if (s.modulus == 0.0 && k != n - 1)
      fail(
          fmt::format("surfaces.modulus[{}] = 0 (failure surface) is allowed only on the "
                      "outermost surface",
                      k));
  }
  if (m.form == SurfaceForm::stress_ratio && !(m.surfaces.back().radius < 1.0))
    fail(
        fmt::format("surfaces.radius[{}] = {} must be < 1 in the stress_ratio form (|q/p| < 1 "
                    "keeps sigma1 and sigma2 compressive)",
                    n - 1, m.surfaces.back().radius));
  if (!(std::isfinite(m.dilatancy.rate) && m.dilatancy.rate >= 0.0))
    fail(fmt::format("dilatancy.rate = {} must be finite and >= 0", m.dilatancy.rate));
  if (!(std::isfinite(m.dilatancy.stress_ratio) && m.dilatancy.stress_ratio > 0.0))
    fail(fmt::format("dilatancy.stress_ratio = {} must be finite and > 0",
                     m.dilatancy.stress_ratio));
  const RecallFading& fade = m.recall_fading;
  if (!(std::isfinite(fade.strain) && fade.strain >= 0.0))
    fail(fmt::format("recall_fading.strain = {} must be finite and >= 0 (0 = no fading)",
                     fade.strain));
  if (!(fade.floor >= 0.0 && fade.floor <= 1.0))
    fail(fmt::format("recall_fading.floor = {} must be in [0, 1]", fade.floor));
  if (fade.on() && !m.has_recall())
    fail(fmt::format(
        "recall_fading.strain = {} > 0 needs recall to fade: set surfaces.recall > 0 on some "
        "surface, or recall_fading.strain = 0",
        fade.strain));
  const double h = m.densification.hardening;
  if (!(std::isfinite(h) && h >= 0.0))
    fail(fmt::format("densification.hardening = {} must be finite and >= 0 (0 = off)", h));
  if (h > 0.0 && m.dilatancy.rate == 0.0)
    fail(
        fmt::format("densification.hardening = {} > 0 needs plastic compaction to feed it: set "
                    "dilatancy.rate > 0, or densification.hardening = 0",
                    h));
  if (h > 0.0 && m.surfaces.front().modulus == 0.0)
    fail(fmt::format(
        "densification.hardening = {} > 0 needs a hardening surface (modulus > 0) to grow", h));
  const RecallThreshold& th = m.recall_threshold;
  if (!(th.fraction >= 0.0 && th.fraction < 1.0))
    fail(fmt::format("recall_threshold.fraction = {} must be in [0, 1) (0 = no threshold)",
                     th.fraction));
  if (!(th.memory >= 0.0 && th.memory <= 1.0))
    fail(fmt::format("recall_threshold.memory = {} must be in [0, 1] (0 = no memory)", th.memory));
  if (!(th.initial >= 0.0 && th.initial <= 1.0))
    fail(fmt::format("recall_threshold.initial = {} must be in [0, 1]", th.initial));
  if (th.on() && !m.has_recall())
    fail(fmt::format(
        "recall_threshold.fraction = {} > 0 needs recall to act beyond it: set surfaces.recall > "
        "0 on some surface, or recall_threshold.fraction = 0",
        th.fraction));
  if (th.on() && n < 2)
    fail(fmt::format(
        "recall_threshold.fraction = {} > 0 needs at least 2 surfaces (a_j = fraction (R_n - "
        "R_j) is measured to the outermost one)",
        th.fraction));
  if ((th.memory > 0.0 || th.initial > 0.0) && !th.on())
    fail(
        fmt::format("recall_threshold.memory = {} and initial = {} need a threshold: set "
                    "recall_threshold.fraction > 0",
                    th.memory, th.initial));
  if (!(std::isfinite(m.viscosity) && m.viscosity >= 0.0))
    fail(fmt::format("model.viscosity = {} must be finite and >= 0 (0 = rate independent)",
                     m.viscosity));
}

std::vector<input::KeyDoc> model_file_keys() {
  // The ranges are validate()'s rules, in words; [x] is q (stress form) or q/p (ratio form).
  return {
      {"model", "name", "string", "\"model\"", "", "label written into outputs"},
      {"model", "form", "string", "\"stress\"", "\"stress\", \"stress_ratio\"",
       "the variable the surfaces live on: x = q (radii, moduli in stress units) or x = η = q/p "
       "(dimensionless; nested cones)"},
      {"model", "viscosity", "number", "0", "≥ 0",
       "Perzyna overstress viscosity η_v; 0: rate independent [x·time]"},
      {"model", "stress_unit", "string", "\"k_n\"", "",
       "label of the stresses, written into outputs"},
      {"model", "time_unit", "string", "\"t_s\"", "", "label of the times, written into outputs"},
      {"elasticity", "shear_modulus", "number", "required", "> 0", "G at p_ref [stress]"},
      {"elasticity", "bulk_modulus", "number", "shear_modulus", "> 0", "K at p_ref [stress]"},
      {"elasticity", "reference_pressure", "number", "1", "> 0",
       "p_ref of K, G ∝ (p/p_ref)^n [stress]"},
      {"elasticity", "exponent", "number", "0", "0 … 1", "n; 0: constant moduli"},
      {"surfaces", "radius", "number or array of numbers", "required",
       "1 … 1000 surfaces, each > 0, strictly increasing; < 1 in the stress_ratio form",
       "R_1 < R_2 < … < R_n, innermost first [x]"},
      {"surfaces", "modulus", "number or array of numbers", "required",
       "≥ 0, strictly decreasing; 0 only on the outermost",
       "H_1 > … > H_n: the tangent plastic modulus while on surface k; H_n = 0 makes surface n "
       "the failure surface [x]"},
      {"surfaces", "recall", "number or array of numbers", "0", "≥ 0; 0 on a failure surface",
       "Armstrong–Frederick recall ζ_k of each surface (a number: the same for all)"},
      {"dilatancy", "rate", "number", "0", "≥ 0",
       "d_0 of dε_v^p = d_0 (1 − |η|/M_d) |dγ^p|; 0: no coupling"},
      {"dilatancy", "stress_ratio", "number", "1", "> 0",
       "M_d: compaction below this stress ratio, dilation above"},
      {"recall_fading", "strain", "number", "0", "≥ 0; > 0 needs some recall",
       "κ₀ of ζ_j(κ) = ζ_j⁰ [r + (1 − r) e^{−κ/κ₀}], κ the accumulated plastic shear strain "
       "(docs/plasticity.md §2); 0: off"},
      {"recall_fading", "floor", "number", "0", "0 … 1",
       "r: the share of the recall that never fades"},
      {"recall_threshold", "fraction", "number", "0",
       "0 … 1 (1 excluded); > 0 needs some recall and at least 2 surfaces",
       "θ: element j recalls only the part of its centre's excursion beyond a_j = θ (R_n − R_j) "
       "(docs/plasticity.md §7); 0: plain recall"},
      {"recall_threshold", "memory", "number", "0", "0 … 1; > 0 needs fraction > 0",
       "β: with memory the threshold starts at initial · a_j and takes up the share β of every "
       "outward excursion beyond it, up to a_j; 0: a fixed a_j"},
      {"recall_threshold", "initial", "number", "0", "0 … 1; > 0 needs fraction > 0",
       "a_j(0) / a_j, the threshold's virgin value with memory"},
      {"densification", "hardening", "number", "0",
       "≥ 0; > 0 needs dilatancy.rate > 0 and a hardening surface",
       "h of R_j = R_j⁰ (1 + h ε_c), ε_c the compaction of the hardening surfaces' flow "
       "(docs/plasticity.md §3); 0: off"},
  };
}

ModelParameters parse_model(const std::string& text, const std::string& source,
                            const std::vector<std::string>& overrides) {
  toml::table root = input::parse_toml(text, source);
  const std::vector<input::KeyDoc> keys = model_file_keys();
  input::apply_overrides(
      root, overrides, source,
      input::override_schema(keys, "model", "elasticity.shear_modulus=200 or model.form=stress"));
  input::check_tables(root, source, input::top_level_tables(keys));
  // The values are read as written (NaN included) and checked by validate(), which the
  // fitted models go through too.
  auto table = [&](const char* name) {
    return input::Table(root[name].as_table(), name, source, input::key_names(keys, name));
  };
  ModelParameters m;
  const input::Table model = table("model");
  m.name = model.text("name", m.name);
  m.form = model.choice("form", "stress", {"stress", "stress_ratio"}) == "stress"
               ? SurfaceForm::stress
               : SurfaceForm::stress_ratio;
  m.viscosity = model.number("viscosity").value_or(0.0);
  m.stress_unit = model.text("stress_unit", m.stress_unit);
  m.time_unit = model.text("time_unit", m.time_unit);

  const input::Table el = table("elasticity");
  if (!el.present()) throw Error(fmt::format("{}: the [elasticity] table is missing", source));
  // Missing is told apart from a NaN value (which validate() rejects with its value).
  if (!el.has("shear_modulus"))
    throw Error(fmt::format("{} (a number > 0) is missing", el.where("shear_modulus")));
  m.elasticity.shear_modulus = *el.number("shear_modulus");
  m.elasticity.bulk_modulus = el.number("bulk_modulus").value_or(m.elasticity.shear_modulus);
  m.elasticity.reference_pressure = el.number("reference_pressure").value_or(1.0);
  m.elasticity.exponent = el.number("exponent").value_or(0.0);

  const input::Table sf = table("surfaces");
  if (!sf.present()) throw Error(fmt::format("{}: the [surfaces] table is missing", source));
  const std::vector<double> radius = sf.numbers("radius", 0);
  if (!sf.has("radius")) throw Error(fmt::format("{} is missing", sf.where("radius")));
  const std::vector<double> modulus = sf.numbers("modulus", radius.size());
  if (!sf.has("modulus")) throw Error(fmt::format("{} is missing", sf.where("modulus")));
  std::vector<double> recall = sf.numbers("recall", radius.size());
  if (!sf.has("recall")) recall.assign(radius.size(), 0.0);
  if (modulus.size() != radius.size() || recall.size() != radius.size())
    throw Error(
        fmt::format("{}: surfaces.radius ({}), surfaces.modulus ({}) and surfaces.recall "
                    "({}) must have the same length",
                    source, radius.size(), modulus.size(), recall.size()));
  for (std::size_t k = 0; k < radius.size(); ++k)
    m.surfaces.push_back({radius[k], modulus[k], recall[k]});

  const input::Table di = table("dilatancy");
  m.dilatancy.rate = di.number("rate").value_or(0.0);
  m.dilatancy.stress_ratio = di.number("stress_ratio").value_or(1.0);

  const input::Table fa = table("recall_fading");
  m.recall_fading.strain = fa.number("strain").value_or(0.0);
  m.recall_fading.floor = fa.number("floor").value_or(0.0);

  const input::Table th = table("recall_threshold");
  m.recall_threshold.fraction = th.number("fraction").value_or(0.0);
  m.recall_threshold.memory = th.number("memory").value_or(0.0);
  m.recall_threshold.initial = th.number("initial").value_or(0.0);

  const input::Table de = table("densification");
  m.densification.hardening = de.number("hardening").value_or(0.0);
  validate(m, source);
  return m;
}

ModelParameters load_model(const std::string& path, const std::vector<std::string>& overrides) {
  std::ifstream in(path);
  if (!in) throw Error(fmt::format("cannot read model file {}", path));
  std::stringstream buffer;
  buffer << in.rdbuf();
  return parse_model(buffer.str(), path, overrides);
}

namespace {

/// A TOML basic string: quotes, backslashes and control characters escaped (a name with a
/// newline was written raw and could not be read back: found by fuzz/fuzz_model).
std::string quoted(const std::string& text) {
  std::string out = "\"";
  for (const char c : text) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (u < 0x20 || u == 0x7f) {
      out += fmt::format("\\u{:04X}", static_cast<unsigned>(u));
    } else {
      out += c;
    }
  }
  return out + '"';
}

}  // namespace

std::string to_toml(const ModelParameters& m) {
  auto list = [&](auto field) {
    std::string s = "[";
    for (std::size_t k = 0; k < m.surfaces.size(); ++k)
      s += (k ? ", " : "") + toml_number(field(m.surfaces[k]));
    return s + "]";
  };
  std::string out;
  out += fmt::format("[model]\nname = {}\nform = \"{}\"\nviscosity = {}\n", quoted(m.name),
                     form_name(m.form), toml_number(m.viscosity));
  out += fmt::format("stress_unit = {}\ntime_unit = {}\n\n", quoted(m.stress_unit),
                     quoted(m.time_unit));
  out += fmt::format(
      "[elasticity]\nshear_modulus = {}\nbulk_modulus = {}\nreference_pressure = "
      "{}\nexponent = {}\n\n",
      toml_number(m.elasticity.shear_modulus), toml_number(m.elasticity.bulk_modulus),
      toml_number(m.elasticity.reference_pressure), toml_number(m.elasticity.exponent));
  out += "[surfaces]\n";
  out += "radius = " + list([](const Surface& s) { return s.radius; }) + "\n";
  out += "modulus = " + list([](const Surface& s) { return s.modulus; }) + "\n";
  out += "recall = " + list([](const Surface& s) { return s.recall; }) + "\n\n";
  out += fmt::format("[dilatancy]\nrate = {}\nstress_ratio = {}\n", toml_number(m.dilatancy.rate),
                     toml_number(m.dilatancy.stress_ratio));
  // The new tables only when they are used: a model without them writes the same text as
  // before they existed (outputs stay byte-identical).
  if (m.recall_fading.strain != 0.0 || m.recall_fading.floor != 0.0)
    out += fmt::format("\n[recall_fading]\nstrain = {}\nfloor = {}\n",
                       toml_number(m.recall_fading.strain), toml_number(m.recall_fading.floor));
  const RecallThreshold& th = m.recall_threshold;
  if (th.fraction != 0.0 || th.memory != 0.0 || th.initial != 0.0)
    out += fmt::format("\n[recall_threshold]\nfraction = {}\nmemory = {}\ninitial = {}\n",
                       toml_number(th.fraction), toml_number(th.memory), toml_number(th.initial));
  if (m.densification.hardening != 0.0)
    out +=
        fmt::format("\n[densification]\nhardening = {}\n", toml_number(m.densification.hardening));
  return out;
}

std::vector<double> element_compliances(const ModelParameters& m) {
  std::vector<double> c(m.surfaces.size());
  double previous = 0.0;  // 1/H_0
  for (std::size_t j = 0; j < c.size(); ++j) {
    const double h = m.surfaces[j].modulus;
    if (h == 0.0) {
      c[j] = kInf;
      continue;
    }
    const double inverse = 1.0 / h;
    // Moduli decrease strictly (validate), so c_j > 0. The difference is taken of the
    // inverses so that moduli spanning many decades keep their accuracy.
    c[j] = inverse - previous;
    previous = inverse;
  }
  return c;
}

ModelParameters mroz_from_iwan(const std::vector<double>& stiffness,
                               const std::vector<double>& yield_strain) {
  require(!stiffness.empty() && stiffness.size() == yield_strain.size(),
          "mroz_from_iwan: stiffness and yield_strain need the same, non-zero length");
  std::vector<std::size_t> order(stiffness.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return yield_strain[a] < yield_strain[b]; });
  ModelParameters m;
  m.name = "Mroz equivalent of an Iwan system";
  const double g = std::accumulate(stiffness.begin(), stiffness.end(), 0.0);
  m.elasticity.shear_modulus = g;
  m.elasticity.bulk_modulus = g;
  double remaining = g;  // Σ k_i of the elements still elastic
  for (std::size_t r = 0; r < order.size(); ++r) {
    const double eps_y = yield_strain[order[r]];
    double force = 0.0;
    for (std::size_t i = 0; i < stiffness.size(); ++i)
      force += stiffness[i] * std::min(eps_y, yield_strain[i]);
    remaining -= stiffness[order[r]];
    const double tangent = r + 1 == order.size() ? 0.0 : remaining;
    const double h = tangent <= 0.0 ? 0.0 : 1.0 / (1.0 / tangent - 1.0 / g);
    m.surfaces.push_back({force, h, 0.0});
  }
  validate(m, "mroz_from_iwan");
  return m;
}

Material::Material(const ModelParameters& m) : model(&m), compliance(element_compliances(m)) {
  for (const Surface& s : m.surfaces) {
    radius.push_back(s.radius);
    recall.push_back(s.recall);
  }
  const RecallThreshold& th = m.recall_threshold;
  if (th.on()) {
    // ζ̃ = ζ / (1 − θ): saturation at a_j + (1 − θ) / (ζ_j c_j), which is R_n − R_j for an
    // element that saturated there without the threshold.
    const double outer = radius.back();
    for (std::size_t j = 0; j < radius.size(); ++j) {
      recall[j] /= 1.0 - th.fraction;
      threshold.push_back(recall[j] > 0.0 ? th.fraction * (outer - radius[j]) : 0.0);
    }
  }
}

double Material::virgin_threshold(int j) const {
  if (threshold.empty()) return 0.0;
  const RecallThreshold& th = model->recall_threshold;
  return th.has_memory() ? th.initial * threshold[j] : threshold[j];
}

double Material::recall_factor(double kappa) const {
  const RecallFading& f = model->recall_fading;
  if (!f.on()) return 1.0;
  return f.floor + (1.0 - f.floor) * std::exp(-kappa / f.strain);
}

double Material::recall_factor_slope(double kappa) const {
  const RecallFading& f = model->recall_fading;
  if (!f.on()) return 0.0;
  return -(1.0 - f.floor) * std::exp(-kappa / f.strain) / f.strain;
}

double Material::bulk(double p) const {
  const auto& e = model->elasticity;
  if (e.exponent == 0.0) return e.bulk_modulus;
  return e.bulk_modulus * std::pow(std::max(p, 0.0) / e.reference_pressure, e.exponent);
}

double Material::shear(double p) const {
  const auto& e = model->elasticity;
  if (e.exponent == 0.0) return e.shear_modulus;
  return e.shear_modulus * std::pow(std::max(p, 0.0) / e.reference_pressure, e.exponent);
}

}  // namespace shakedown::plasticity
