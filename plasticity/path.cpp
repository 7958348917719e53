#include "plasticity/path.hpp"

#include <fmt/format.h>

#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <utility>

#include "common/cyclic_load.hpp"
#include "common/dem_run_file.hpp"
#include "common/error.hpp"
#include "common/hdf5_io.hpp"
#include "common/key_reference.hpp"
#include "common/toml_input.hpp"

namespace shakedown::plasticity {

namespace {

constexpr double kTwoPi = 2.0 * M_PI;

/// Index i of the table segment [t_i, t_{i+1}) containing t (clamped to the ends).
std::size_t segment(const std::vector<double>& times, double t) {
  const auto it = std::upper_bound(times.begin(), times.end(), t);
  if (it == times.begin()) return 0;
  return std::min<std::size_t>(static_cast<std::size_t>(it - times.begin()) - 1, times.size() - 2);
}

void check_channel(const Channel& c, const std::string& name, const std::string& source) {
  if (c.kind == Channel::Kind::cosine) {
    if (!(std::isfinite(c.base) && std::isfinite(c.range)))
      throw Error(fmt::format("{}: the {} channel needs finite base and range", source, name));
    if (!(c.period > 0.0 && std::isfinite(c.period)))
      throw Error(
          fmt::format("{}: the {} channel's period = {} must be > 0", source, name, c.period));
    return;
  }
  if (c.times.size() < 2 || c.times.size() != c.values.size())
    throw Error(
        fmt::format("{}: the {} table needs at least 2 rows of (time, value), has {} "
                    "times and {} values",
                    source, name, c.times.size(), c.values.size()));
  for (std::size_t i = 0; i < c.times.size(); ++i) {
    if (!std::isfinite(c.times[i]) || !std::isfinite(c.values[i]))
      throw Error(fmt::format("{}: row {} of the {} table is not finite", source, i + 1, name));
    if (i > 0 && !(c.times[i] > c.times[i - 1]))
      throw Error(
          fmt::format("{}: the times of the {} table must increase strictly (row {}: "
                      "{} after {})",
                      source, name, i + 1, c.times[i], c.times[i - 1]));
  }
}

}  // namespace

void check_path_length(const LoadPath& path, const std::string& source) {
  // A table is not extended: a path that asks for more cycles than its table holds would
  // hold the last row's values and report the missing cycles as done.
  for (const Channel* c : {&path.p, &path.q}) {
    if (c->kind != Channel::Kind::table || c->times.empty()) continue;
    const double end = path.end_time();
    if (c->times.back() < end * (1.0 - 1e-12))
      throw Error(fmt::format(
          "{}: the path table ends at t = {:.10g}, before the {} cycles × period {:.10g} = "
          "{:.10g} asked for; extend the table or ask for at most {} cycles",
          source, c->times.back(), path.cycles, path.period, end,
          std::max(0.0, std::floor(c->times.back() / path.period * (1.0 + 1e-12)))));
  }
}

namespace {

void check_path(const LoadPath& path, const std::string& source) {
  check_channel(path.p, path.p.control == Control::stress ? "p" : "eps_v", source);
  check_channel(path.q, path.q.control == Control::stress ? "q" : "gamma", source);
  if (!(std::isnormal(path.period) && path.period > 0.0 &&
        std::isfinite(path.period * path.cycles)))
    throw Error(
        fmt::format("{}: path.period = {} must be a normal number > 0 with path.period × "
                    "path.cycles finite",
                    source, path.period));
  if (path.cycles < 1 || path.cycles > 100'000'000)
    throw Error(fmt::format("{}: path.cycles = {} must be in 1 … 100000000", source, path.cycles));
  if (path.p.control == Control::stress) {
    // p must stay positive where it matters; for cosine channels the extremes are known.
    const double p_min = path.p.kind == Channel::Kind::cosine
                             ? std::min(path.p.base, path.p.base + path.p.range)
                             : *std::min_element(path.p.values.begin(), path.p.values.end());
    if (!(p_min > 0.0))
      throw Error(
          fmt::format("{}: the mean stress p must stay > 0 (compression positive); the "
                      "path reaches p = {}",
                      source, p_min));
  }
  check_path_length(path, source);
}

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(fmt::format("cannot read {}", path));
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

/// Reads a CSV with a header row; header names may carry a " [unit]" suffix.
/// `text` as it may go into a message: printable ASCII kept, other bytes as \xNN, at most
/// 40 characters (a binary file's bytes must not reach the terminal).
std::string printable(const std::string& text) {
  std::string out;
  for (const char c : text) {
    if (out.size() >= 40) return out + "…";
    const auto byte = static_cast<unsigned char>(c);
    out += byte >= 0x20 && byte < 0x7f ? std::string(1, c) : fmt::format("\\x{:02x}", byte);
  }
  return out;
}

/// Throws unless `line` (line `row` of `path`) is text: no control bytes but tab and CR.
void require_text(const std::string& path, int row, const std::string& line) {
  for (std::size_t i = 0; i < line.size(); ++i) {
    const auto byte = static_cast<unsigned char>(line[i]);
    if ((byte < 0x20 && byte != '\t' && byte != '\r') || byte == 0x7f)
      throw Error(
          fmt::format("{}:{}: byte {} is 0x{:02x}: this is not a text CSV file (a path "
                      "table is a header such as t,p,q then rows of numbers)",
                      path, row, i + 1, byte));
  }
}

std::vector<std::pair<std::string, std::vector<double>>> read_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(fmt::format("cannot read path table {}", path));
  std::string line;
  if (!std::getline(in, line)) throw Error(fmt::format("{}: empty file", path));
  require_text(path, 1, line);
  std::vector<std::pair<std::string, std::vector<double>>> columns;
  {
    std::stringstream header(line);
    std::string name;
    while (std::getline(header, name, ',')) {
      const auto bracket = name.find('[');
      if (bracket != std::string::npos) name = name.substr(0, bracket);
      name.erase(0, name.find_first_not_of(" \t\r"));
      name.erase(name.find_last_not_of(" \t\r") + 1);
      columns.push_back({name, {}});
    }
  }
  int row = 1;
  while (std::getline(in, line)) {
    ++row;
    require_text(path, row, line);
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::stringstream cells(line);
    std::string cell;
    std::size_t k = 0;
    while (std::getline(cells, cell, ',')) {
      if (k >= columns.size())
        throw Error(fmt::format("{}:{}: more cells than header columns", path, row));
      cell.erase(0, cell.find_first_not_of(" \t\r"));
      cell.erase(cell.find_last_not_of(" \t\r") + 1);
      char* end = nullptr;
      const double v = std::strtod(cell.c_str(), &end);
      if (cell.empty() || end != cell.c_str() + cell.size())
        throw Error(fmt::format("{}:{}: cell {} = \"{}\" is not a number", path, row, k + 1,
                                printable(cell)));
      columns[k++].second.push_back(v);
    }
    if (!line.empty() && (line.back() == ',' ||
                          (line.size() > 1 && line.back() == '\r' && line[line.size() - 2] == ',')))
      throw Error(fmt::format("{}:{}: the row ends with an empty cell", path, row));
    if (k != columns.size())
      throw Error(fmt::format("{}:{}: {} cells, the header has {}", path, row, k, columns.size()));
  }
  return columns;
}

}  // namespace

double Channel::value(double t) const {
  if (kind == Kind::cosine) return base + 0.5 * range * (1.0 - std::cos(kTwoPi * t / period));
  if (t <= times.front()) return values.front();
  if (t >= times.back()) return values.back();
  const std::size_t i = segment(times, t);
  const double w = (t - times[i]) / (times[i + 1] - times[i]);
  return values[i] + w * (values[i + 1] - values[i]);
}

double Channel::rate(double t) const {
  if (kind == Kind::cosine) return 0.5 * range * kTwoPi / period * std::sin(kTwoPi * t / period);
  if (t < times.front() || t >= times.back()) return 0.0;
  const std::size_t i = segment(times, t);
  return (values[i + 1] - values[i]) / (times[i + 1] - times[i]);
}

std::vector<double> LoadPath::breakpoints() const {
  std::vector<double> out;
  const double end = end_time();
  auto add = [&](const Channel& c) {
    if (c.kind == Channel::Kind::cosine) {
      if (c.range == 0.0) return;
      const double half = 0.5 * c.period;
      for (long k = 1; static_cast<double>(k) * half < end; ++k)
        out.push_back(static_cast<double>(k) * half);
    } else {
      for (double t : c.times)
        if (t > 0.0 && t < end) out.push_back(t);
    }
  };
  add(p);
  add(q);
  std::sort(out.begin(), out.end());
  // Merge times closer than a relative 1e-12 of the end (a knot at a half period).
  std::vector<double> merged;
  for (double t : out)
    if (merged.empty() || t - merged.back() > 1e-12 * end) merged.push_back(t);
  return merged;
}

LoadPath cyclic_biaxial_path(double p0, double amplitude, double period, int cycles) {
  if (!(p0 > 0.0 && std::isfinite(p0)))
    throw Error(fmt::format("cyclic path: p0 = {} must be finite and > 0", p0));
  if (!(amplitude >= 0.0 && std::isfinite(amplitude)))
    throw Error(fmt::format("cyclic path: amplitude = {} must be finite and >= 0", amplitude));
  if (cycles < 1) throw Error(fmt::format("cyclic path: cycles = {} must be >= 1", cycles));
  // A subnormal period has no half period (0.5 T rounds to 0: the breakpoints never end),
  // and cycles × T must be a time.
  if (!(std::isnormal(period) && period > 0.0 && std::isfinite(period * cycles)))
    throw Error(fmt::format(
        "cyclic path: period = {} must be a normal number > 0 with period × cycles ({}) finite",
        period, cycles));
  LoadPath path;
  // The Channel cosine base + range (1 − cos 2πt/T)/2 with range = q_range() is CyclicLoad's
  // q(t) and p(t) to the last bit (the halving is exact): the DEM's load, one definition.
  const double q_range = CyclicLoad{p0, amplitude, period, 0.0}.q_range();
  path.q = {Control::stress, Channel::Kind::cosine, 0.0, q_range, period, {}, {}};
  path.p = {Control::stress, Channel::Kind::cosine, p0, q_range, period, {}, {}};
  path.period = period;
  path.cycles = cycles;
  path.p0 = p0;
  path.amplitude = amplitude;
  path.description = fmt::format(
      "DEM biaxial path: sigma1 = P0, sigma2 = P0 (1 + (A/2)(1 - cos 2 pi t/T)), P0 = {:.17g}, "
      "A = {:.17g}, T = {:.17g}, {} cycles",
      p0, amplitude, period, cycles);
  return path;
}

LoadPath path_from_dem_file(const std::string& h5_path, bool require_cycles) {
  io::H5Reader in(h5_path);
  const run_file::DemRunMeta meta = run_file::read_dem_run_meta(in);
  const double p0 = meta.p0, amplitude = meta.amplitude, period = meta.period;
  const auto cycles = meta.cycles_done;
  if (cycles < 1 && require_cycles)
    throw Error(
        fmt::format("{}: /meta cycles_done = {}: the run has no complete cycle", h5_path, cycles));
  LoadPath path = cyclic_biaxial_path(p0, amplitude, period,
                                      static_cast<int>(std::max<std::int64_t>(1, cycles)));
  path.stress_unit = meta.stress_unit;
  path.time_unit = meta.time_unit;
  path.description += fmt::format(" (from {})", h5_path);
  path.source_file = h5_path;

  // The history holds the applied stresses: a damaged one is named here, not fitted. They
  // are the path by construction (both sides use CyclicLoad). Its columns are checked as
  // compare and fit check them (common/dem_run_file.hpp), so that a damaged file is refused
  // wherever it is read.
  const Table history = in.read_table(run_file::kHistory);
  for (const char* name : {"t", "sigma1", "sigma2"})
    if (!history.has_column(name))
      throw Error(fmt::format("{}: /history/{} is missing: the file is damaged", h5_path, name));
  run_file::check_run_tables(Table{}, history, h5_path);
  return path;
}

std::vector<input::KeyDoc> path_file_keys() {
  // Each kind reads some of the keys (parse_path); "(cyclic)" etc. in the meaning says which.
  return {
      {"path", "kind", "string", "required", "\"cyclic\", \"table\", \"dem\"",
       "cyclic: the DEM's cyclic biaxial loading; table: a CSV of p or ε_v and q or γ against t; "
       "dem: the path a DEM run file applied"},
      {"path", "p0", "number", "required", "> 0", "(cyclic) confining pressure P0 [stress]"},
      {"path", "amplitude", "number", "required", "≥ 0",
       "(cyclic) Δσ: q = (P0 Δσ/4)(1 − cos 2πt/t0), p = P0 + q"},
      {"path", "period", "number", "required", "> 0",
       "(cyclic, table) the cycle length t0 [time]; a table is not repeated: it must reach "
       "cycles × period"},
      {"path", "cycles", "number", "required", "a whole number, 1 … 1e8",
       "(cyclic, table) the path ends at cycles × period"},
      {"path", "stress_unit", "string", "\"k_n\"", "", "(cyclic, table) label of the stresses"},
      {"path", "time_unit", "string", "\"t_s\"", "", "(cyclic, table) label of the times"},
      {"path", "file", "string", "required", "an existing file, relative to the path file",
       "(table) a CSV with a column t and p or eps_v, q or gamma as the controls ask; (dem) a "
       "DEM run file (HDF5), whose path is rebuilt from /meta and checked against /history"},
      {"path", "p_control", "string", "required", "\"stress\", \"strain\"",
       "(table) whether the first component is p (stress) or ε_v (strain)"},
      {"path", "q_control", "string", "required", "\"stress\", \"strain\"",
       "(table) whether the second component is q (stress) or γ (strain)"},
  };
}

LoadPath parse_path(const std::string& text, const std::string& source,
                    const std::string& directory, const std::vector<std::string>& overrides) {
  toml::table root = input::parse_toml(text, source);
  const std::vector<input::KeyDoc> all_keys = path_file_keys();
  input::apply_overrides(
      root, overrides, source,
      input::override_schema(all_keys, "path", "path.cycles=20 or path.kind=cyclic"));
  input::check_tables(root, source, input::top_level_tables(all_keys));
  const toml::table* raw = root["path"].as_table();
  if (!raw) throw Error(fmt::format("{}: the [path] table is missing", source));
  const std::vector<std::string> kinds = {"cyclic", "table", "dem"};
  const std::string kind = input::Table(raw, "path", source, input::key_names(all_keys, "path"))
                               .choice("kind", "", kinds);
  if (kind.empty())
    throw Error(fmt::format("{}: path.kind (a string: \"cyclic\", \"table\" or \"dem\") is missing",
                            source));
  // The keys each kind reads; the others are refused.
  std::vector<std::string> keys = {"kind"};
  if (kind == "cyclic")
    keys.insert(keys.end(), {"p0", "amplitude", "period", "cycles", "stress_unit", "time_unit"});
  else if (kind == "dem")
    keys.insert(keys.end(), {"file"});
  else
    keys.insert(keys.end(),
                {"file", "p_control", "q_control", "period", "cycles", "stress_unit", "time_unit"});
  const input::Table table(raw, "path", source, keys);
  auto resolve = [&](const std::string& file) {
    std::filesystem::path f(file);
    return f.is_absolute() ? f.string() : (std::filesystem::path(directory) / f).string();
  };
  auto cycles_of = [&] {
    const double cycles = table.required_number("cycles", input::closed(1, 1e8));
    if (cycles != std::floor(cycles))
      throw Error(
          fmt::format("{} = {} must be a whole number in 1 … 1e8", table.where("cycles"), cycles));
    return static_cast<int>(cycles);
  };
  if (kind == "cyclic") {
    const int cycles = cycles_of();
    // The ranges of path_file_keys(), checked here so that the message names the file, line
    // and key; cyclic_biaxial_path's own checks (a period too small for its half) remain.
    const double p0 = table.required_number("p0", input::above(0.0));
    const double amplitude = table.required_number("amplitude", input::at_least(0.0));
    const double period = table.required_number("period", input::above(0.0));
    LoadPath path;
    try {
      path = cyclic_biaxial_path(p0, amplitude, period, cycles);
    } catch (const Error& e) {
      throw Error(fmt::format("{}: {}", source, e.what()));
    }
    path.stress_unit = table.text("stress_unit", path.stress_unit);
    path.time_unit = table.text("time_unit", path.time_unit);
    return path;
  }
  if (kind == "dem") return path_from_dem_file(resolve(table.required_text("file")));
  LoadPath path;
  auto control = [&](const char* key) {
    if (!table.has(key))
      throw Error(fmt::format("{} (\"stress\" or \"strain\") is missing", table.where(key)));
    return table.choice(key, "", {"stress", "strain"}) == "stress" ? Control::stress
                                                                   : Control::strain;
  };
  path.p.control = control("p_control");
  path.q.control = control("q_control");
  path.period = table.required_number("period", input::above(0.0));
  path.cycles = cycles_of();
  path.stress_unit = table.text("stress_unit", path.stress_unit);
  path.time_unit = table.text("time_unit", path.time_unit);
  const std::string file = resolve(table.required_text("file"));
  path.source_file = file;
  const auto columns = read_csv(file);
  auto column = [&](const std::string& name) -> const std::vector<double>& {
    for (const auto& [n, v] : columns)
      if (n == name) return v;
    throw Error(
        fmt::format("{}: column \"{}\" is missing (header names: t and p or eps_v, q or "
                    "gamma, as the controls ask)",
                    file, name));
  };
  const std::string p_name = path.p.control == Control::stress ? "p" : "eps_v";
  const std::string q_name = path.q.control == Control::stress ? "q" : "gamma";
  for (Channel* c : {&path.p, &path.q}) {
    c->kind = Channel::Kind::table;
    c->times = column("t");
    c->values = column(c == &path.p ? p_name : q_name);
  }
  if (path.p.times.size() < 2)
    throw Error(fmt::format("{}: the path table needs at least 2 rows of data, has {}", file,
                            path.p.times.size()));
  if (path.p.times.front() != 0.0)
    throw Error(fmt::format("{}: the table must start at t = 0 (first t = {})", file,
                            path.p.times.front()));
  path.description =
      fmt::format("table path from {} ({} {}-controlled, {} {}-controlled)", file, p_name,
                  p_name == "p" ? "stress" : "strain", q_name, q_name == "q" ? "stress" : "strain");
  check_path(path, file);
  return path;
}

LoadPath load_path(const std::string& toml_path, const std::vector<std::string>& overrides) {
  // An HDF5 file (whatever its name) is a DEM run: detect it by its signature.
  {
    std::ifstream in(toml_path, std::ios::binary);
    char signature[8] = {};
    if (in.read(signature, 8) && std::string(signature, 8) == std::string("\x89HDF\r\n\x1a\n", 8)) {
      if (!overrides.empty())
        throw Error(
            fmt::format("{}: override \"{}\": the file is a DEM run (HDF5), not a TOML "
                        "path file; overrides change the keys of a path file",
                        toml_path, overrides.front()));
      return path_from_dem_file(toml_path);
    }
  }
  return parse_path(read_file(toml_path), toml_path,
                    std::filesystem::path(toml_path).parent_path().string(), overrides);
}

}  // namespace shakedown::plasticity
