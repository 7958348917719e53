#include "dem/io/checkpoint.hpp"

#include <array>
#include <filesystem>
#include <limits>
#include <sstream>

#include <fmt/format.h>

#include "common/digest.hpp"
#include "common/error.hpp"
#include "common/hdf5_io.hpp"
#include "common/version.hpp"

namespace shakedown::dem {

namespace {

constexpr const char* kKind = "dem run checkpoint";
constexpr const char* kMeta = "/meta";
constexpr const char* kRun = "/run";
constexpr const char* kState = "/state";
constexpr const char* kParticles = "/state/particles";
constexpr const char* kPairs = "/state/pairs";
constexpr const char* kBuild = "/state/build";

/// The per-disk arrays of Particles that a checkpoint stores, by name (masses and inverse
/// radii are derived from the radii when the system is rebuilt).
template <class P>
auto disk_arrays(P& p) {
  return std::array{std::pair{"x", &p.x},   std::pair{"y", &p.y},   std::pair{"vx", &p.vx},
                    std::pair{"vy", &p.vy}, std::pair{"w", &p.w},   std::pair{"ax", &p.ax},
                    std::pair{"ay", &p.ay}, std::pair{"aw", &p.aw}, std::pair{"bx", &p.bx},
                    std::pair{"by", &p.by}, std::pair{"bw", &p.bw}, std::pair{"cx", &p.cx},
                    std::pair{"cy", &p.cy}, std::pair{"cw", &p.cw}, std::pair{"ex", &p.ex},
                    std::pair{"ey", &p.ey}, std::pair{"ew", &p.ew}, std::pair{"radius", &p.radius}};
}

template <class T>
std::vector<std::int64_t> widened(const std::vector<T>& v) {
  return {v.begin(), v.end()};
}

template <class T>
std::vector<T> narrowed(const std::vector<std::int64_t>& v, const std::string& path,
                        const std::string& name) {
  std::vector<T> out(v.size());
  for (std::size_t k = 0; k < v.size(); ++k) {
    require(v[k] >= std::numeric_limits<T>::min() && v[k] <= std::numeric_limits<T>::max(),
            fmt::format("{}: {}/{} row {} = {} is out of range: the checkpoint is damaged", path,
                        kPairs, name, k, v[k]));
    out[k] = static_cast<T>(v[k]);
  }
  return out;
}

std::vector<io::Attribute> wall_attributes(const std::string& prefix, const MovingWall& w) {
  return {{prefix + "_origin", w.origin},
          {prefix + "_displacement", w.displacement},
          {prefix + "_v", w.v},
          {prefix + "_a", w.a},
          {prefix + "_b", w.b},
          {prefix + "_c", w.c},
          {prefix + "_e", w.e},
          {prefix + "_mass", w.mass},
          {prefix + "_contact_force", w.contact_force}};
}

MovingWall read_wall(const io::H5Reader& in, const std::string& prefix) {
  MovingWall w;
  auto value = [&](const char* name) { return in.read_double_attribute(kState, prefix + name); };
  w.origin = value("_origin");
  w.displacement = value("_displacement");
  w.v = value("_v");
  w.a = value("_a");
  w.b = value("_b");
  w.c = value("_c");
  w.e = value("_e");
  w.mass = value("_mass");
  w.contact_force = value("_contact_force");
  return w;
}

/// "table.key = value" of the first line where two resolved scenes differ.
std::pair<std::string, std::string> first_difference(const std::string& a, const std::string& b) {
  std::istringstream sa(a), sb(b);
  std::string la, lb, table;
  auto key_of = [&](const std::string& line) {
    std::string text = line.substr(0, line.find("  #"));
    return table.empty() ? text : table + "." + text;
  };
  while (true) {
    const bool more_a = static_cast<bool>(std::getline(sa, la));
    const bool more_b = static_cast<bool>(std::getline(sb, lb));
    if (!more_a && !more_b) return {};
    if (!more_a) la.clear();
    if (!more_b) lb.clear();
    if (la != lb) return {key_of(la), key_of(lb)};
    if (la.size() > 2 && la.front() == '[') table = la.substr(1, la.size() - 2);
  }
}

}  // namespace

std::string checkpoint_path(const std::string& output) {
  std::filesystem::path p(output);
  if (p.extension() == ".h5") p.replace_extension();
  return p.string() + ".checkpoint.h5";
}

std::string resume_scene_text(const Scene& scene) {
  Scene s = scene;
  s.source.clear();
  s.output.checkpoint_every_cycles = 0;
  s.output.paraview = false;
  s.output.progress_seconds = OutputSpec{}.progress_seconds;
  std::string text = to_toml(s);
  // The header comment names the source: dropped with it.
  while (text.starts_with("#")) text.erase(0, text.find('\n') + 1);
  return text;
}

void write_checkpoint(const std::string& path, const Scene& scene, const RunCheckpoint& c) {
  io::H5Writer out(path);
  const std::string scene_text = to_toml(scene);
  out.write_attributes(kMeta, {{"kind", std::string(kKind)},
                               {"program", std::string("shakedown ") + kVersion},
                               {"cycles_done", static_cast<std::int64_t>(c.cycles_done)},
                               {"scene_digest", digest_text(fnv1a64(scene_text))}});
  out.write_text(kMeta, "scene", scene_text, "resolved scene of the run");

  std::vector<std::int64_t> snapshot_cycles;
  for (const Snapshot& s : c.snapshots) snapshot_cycles.push_back(s.cycle);
  out.write_attributes(kRun, {{"cycles_done", static_cast<std::int64_t>(c.cycles_done)},
                              {"t_start", c.t_start},
                              {"gamma_prev", c.gamma_prev},
                              {"eps_v_prev", c.eps_v_prev},
                              {"kinetic_start", c.kinetic_start},
                              {"elastic_start", c.elastic_start},
                              {"wall_work_start", c.ledger_start.wall_work},
                              {"frictional_start", c.ledger_start.frictional_dissipation},
                              {"viscous_start", c.ledger_start.viscous_dissipation},
                              {"wall_seconds", c.wall_seconds}});
  out.write_indices(kRun, "snapshot_cycles", snapshot_cycles, "cycles of /run/snapshots");
  out.write_table("/run/history", c.history);
  out.write_table("/run/cycles", c.cycles);
  write_snapshots(out, scene, c.snapshots, "/run/snapshots");
  const PreparationReport& prep = c.preparation;
  out.write_attributes("/run/preparation", {{"time", prep.time},
                                            {"steps", prep.steps},
                                            {"packing_fraction", prep.packing_fraction},
                                            {"coordination_number", prep.coordination_number},
                                            {"stress_xx", prep.stress_xx},
                                            {"stress_yy", prep.stress_yy},
                                            {"kinetic_energy", prep.kinetic_energy},
                                            {"drift_per_period", prep.drift_per_period},
                                            {"source", prep.source}});

  const SystemState& s = c.system;
  std::vector<io::Attribute> state = {{"time", s.time},
                                      {"time_origin", s.time_origin},
                                      {"steps", s.steps},
                                      {"dt", s.dt},
                                      {"sigma1", s.sigma1},
                                      {"sigma2", s.sigma2},
                                      {"wall_work", s.ledger.wall_work},
                                      {"frictional_dissipation", s.ledger.frictional_dissipation},
                                      {"viscous_dissipation", s.ledger.viscous_dissipation},
                                      {"contacts", s.counters.contacts},
                                      {"sliding", s.counters.sliding},
                                      {"made", s.counters.made},
                                      {"broken", s.counters.broken},
                                      {"max_sliding_fraction", s.counters.max_sliding_fraction},
                                      {"list_builds", s.counters.list_builds}};
  for (const auto& a : wall_attributes("right", s.right)) state.push_back(a);
  for (const auto& a : wall_attributes("top", s.top)) state.push_back(a);
  out.write_attributes(kState, state);
  const std::size_t n = s.particles.size();
  for (const auto& [name, values] : disk_arrays(s.particles))
    out.write_array(kParticles, name, *values, n, 1, "", "per disk (see dem/kernel/system.hpp)");
  out.write_indices(kParticles, "id", s.particles.id, "disk id (generation order)");
  out.write_array(kBuild, "x", s.x_at_build, n, 1, "", "disk centre x at the last list build");
  out.write_array(kBuild, "y", s.y_at_build, n, 1, "", "disk centre y at the last list build");
  const PairList& q = s.pairs;
  const std::size_t m = q.size();
  out.write_indices(kPairs, "first", widened(q.first), "disk row i of the pair (i < j)");
  out.write_indices(kPairs, "second", widened(q.second), "disk row j of the pair");
  out.write_indices(kPairs, "row_start", q.row_start, "pairs of row i: row_start[i] … [i+1]");
  out.write_array(kPairs, "xi", q.xi, m, 1, "", "tangential spring elongation");
  out.write_array(kPairs, "vt_last", q.vt_last, m, 1, "", "tangential velocity, last step");
  out.write_array(kPairs, "damping", q.damping, m, 1, "", "pair damping coefficient");
  out.write_indices(kPairs, "touching", widened(q.touching), "1 if the disks overlapped");
  out.write_indices(kPairs, "sliding", widened(q.sliding), "1 if at the Coulomb cap");
  out.commit();
}

ResumeState resume_state(const std::string& output, const Scene& scene) {
  namespace fs = std::filesystem;
  if (fs::exists(output)) {
    bool finished = false;
    std::string text;
    try {
      const RunResult run = read_run(output);
      const io::H5Reader in(output);
      text = in.read_text(kMeta, "scene");
      finished = !run.status.starts_with("interrupted");
    } catch (const Error&) {
      finished = false;  // damaged or not a run: redone
    }
    if (finished) {
      const std::string stored = resume_scene_text(parse_scene(text, output + ":/meta/scene"));
      const std::string wanted = resume_scene_text(scene);
      if (stored != wanted) {
        const auto [there, here] = first_difference(stored, wanted);
        throw Error(fmt::format(
            "{} holds a finished run of another scene: `{}` there, `{}` in {}; give another "
            "output, or run without --resume to replace it",
            output, there, here, scene.source.empty() ? "this scene" : scene.source));
      }
      return ResumeState::finished;
    }
  }
  return fs::exists(checkpoint_path(output)) ? ResumeState::resumable : ResumeState::fresh;
}

RunCheckpoint read_checkpoint(const std::string& path, const Scene& scene) {
  io::H5Reader in(path);
  const std::string kind =
      in.has_attribute(kMeta, "kind") ? in.read_string_attribute(kMeta, "kind") : "";
  require(kind == kKind, fmt::format("{}: /meta kind = \"{}\": not a shakedown checkpoint "
                                     "(wanted \"{}\")",
                                     path, kind, kKind));
  const std::string program = in.read_string_attribute(kMeta, "program");
  require(program == std::string("shakedown ") + kVersion,
          fmt::format("{}: written by {}, this is shakedown {}: a run resumes only with the "
                      "program that started it (delete the checkpoint to start afresh)",
                      path, program, kVersion));
  // The file's digest (io::H5Reader) covers every byte; a checkpoint without one cannot be
  // told from a damaged one, and resuming from a damaged state gives a wrong history.
  require(in.has_digest() && in.has_attribute(kMeta, "scene_digest"),
          fmt::format("{}: the checkpoint carries no digest of its content and scene, so a "
                      "damaged one cannot be told apart; delete it to start afresh",
                      path));
  const std::string stored_text = in.read_text(kMeta, "scene");
  const std::string scene_digest = in.read_string_attribute(kMeta, "scene_digest");
  require(scene_digest == digest_text(fnv1a64(stored_text)),
          fmt::format("{}: /meta/scene does not match its digest (scene_digest = {}, the text's "
                      "digest {}): the checkpoint is damaged; delete it to start afresh",
                      path, scene_digest, digest_text(fnv1a64(stored_text))));
  const std::string stored = resume_scene_text(parse_scene(stored_text, path + ":/meta/scene"));
  const std::string wanted = resume_scene_text(scene);
  if (stored != wanted) {
    const auto [there, here] = first_difference(stored, wanted);
    throw Error(fmt::format(
        "{} continues a run of another scene: `{}` there, `{}` in {}; resume with the scene "
        "and --set options of the interrupted run, or delete the checkpoint to start afresh",
        path, there, here, scene.source.empty() ? "this scene" : scene.source));
  }

  RunCheckpoint c;
  c.cycles_done = static_cast<int>(in.read_int_attribute(kRun, "cycles_done"));
  c.t_start = in.read_double_attribute(kRun, "t_start");
  c.gamma_prev = in.read_double_attribute(kRun, "gamma_prev");
  c.eps_v_prev = in.read_double_attribute(kRun, "eps_v_prev");
  c.kinetic_start = in.read_double_attribute(kRun, "kinetic_start");
  c.elastic_start = in.read_double_attribute(kRun, "elastic_start");
  c.ledger_start.wall_work = in.read_double_attribute(kRun, "wall_work_start");
  c.ledger_start.frictional_dissipation = in.read_double_attribute(kRun, "frictional_start");
  c.ledger_start.viscous_dissipation = in.read_double_attribute(kRun, "viscous_start");
  c.wall_seconds = in.read_double_attribute(kRun, "wall_seconds");
  c.history = in.read_table("/run/history");
  c.cycles = in.read_table("/run/cycles");
  require(c.cycles_done >= 0 && c.cycles_done <= scene.loading.cycles &&
              static_cast<int>(c.cycles.rows()) == c.cycles_done,
          fmt::format("{}: /run/cycles has {} rows for cycles_done = {} of {}: the checkpoint is "
                      "damaged",
                      path, c.cycles.rows(), c.cycles_done, scene.loading.cycles));
  std::vector<int> snapshot_cycles;
  for (std::int64_t k : in.read_indices(kRun, "snapshot_cycles"))
    snapshot_cycles.push_back(static_cast<int>(k));
  c.snapshots = read_snapshots(in, "/run/snapshots", snapshot_cycles);
  PreparationReport& prep = c.preparation;
  prep.time = in.read_double_attribute("/run/preparation", "time");
  prep.steps = in.read_int_attribute("/run/preparation", "steps");
  prep.packing_fraction = in.read_double_attribute("/run/preparation", "packing_fraction");
  prep.coordination_number = in.read_double_attribute("/run/preparation", "coordination_number");
  prep.stress_xx = in.read_double_attribute("/run/preparation", "stress_xx");
  prep.stress_yy = in.read_double_attribute("/run/preparation", "stress_yy");
  prep.kinetic_energy = in.read_double_attribute("/run/preparation", "kinetic_energy");
  prep.drift_per_period = in.read_double_attribute("/run/preparation", "drift_per_period");
  prep.source = in.read_string_attribute("/run/preparation", "source");

  SystemState& s = c.system;
  auto state = [&](const char* name) { return in.read_double_attribute(kState, name); };
  auto count = [&](const char* name) { return in.read_int_attribute(kState, name); };
  s.time = state("time");
  s.time_origin = state("time_origin");
  s.steps = count("steps");
  s.dt = state("dt");
  s.sigma1 = state("sigma1");
  s.sigma2 = state("sigma2");
  s.ledger.wall_work = state("wall_work");
  s.ledger.frictional_dissipation = state("frictional_dissipation");
  s.ledger.viscous_dissipation = state("viscous_dissipation");
  s.counters.contacts = count("contacts");
  s.counters.sliding = count("sliding");
  s.counters.made = count("made");
  s.counters.broken = count("broken");
  s.counters.max_sliding_fraction = state("max_sliding_fraction");
  s.counters.list_builds = count("list_builds");
  s.right = read_wall(in, "right");
  s.top = read_wall(in, "top");
  for (const auto& [name, values] : disk_arrays(s.particles))
    *values = in.read_array(kParticles, name);
  s.particles.id = in.read_indices(kParticles, "id");
  s.x_at_build = in.read_array(kBuild, "x");
  s.y_at_build = in.read_array(kBuild, "y");
  PairList& q = s.pairs;
  q.first = narrowed<std::int32_t>(in.read_indices(kPairs, "first"), path, "first");
  q.second = narrowed<std::int32_t>(in.read_indices(kPairs, "second"), path, "second");
  q.row_start = in.read_indices(kPairs, "row_start");
  q.xi = in.read_array(kPairs, "xi");
  q.vt_last = in.read_array(kPairs, "vt_last");
  q.damping = in.read_array(kPairs, "damping");
  q.touching = narrowed<std::uint8_t>(in.read_indices(kPairs, "touching"), path, "touching");
  q.sliding = narrowed<std::uint8_t>(in.read_indices(kPairs, "sliding"), path, "sliding");
  require(static_cast<std::int64_t>(s.particles.size()) == scene.grains.count,
          fmt::format("{}: the state holds {} disks, the scene {}: the checkpoint is damaged", path,
                      s.particles.size(), scene.grains.count));
  try {
    const System probe(scene, s);  // checks that the arrays fit together
  } catch (const Error& e) {
    throw Error(fmt::format("{}: {}: the checkpoint is damaged", path, e.what()));
  }
  return c;
}

}  // namespace shakedown::dem
