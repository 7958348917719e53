#include "pipeline/sweep_job.hpp"

#include "pipeline/dem_run_job.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "calibration/dem_run.hpp"
#include "calibration/ensemble.hpp"
#include "common/error.hpp"
#include "common/hdf5_io.hpp"
#include "dem/io/checkpoint.hpp"
#include "dem/io/run_files.hpp"
#include "dem/protocols/biaxial.hpp"
#include "dem/protocols/sample.hpp"

namespace shakedown::pipeline {

namespace fs = std::filesystem;
namespace cal = shakedown::calibration;

namespace {

constexpr const char* kTables[] = {"sweep_summary.csv",     "sweep_limits.csv",
                                   "sweep_ensemble.csv",    "sweep_design.csv",
                                   "sweep_refinement.json", "sweep_refine_options.txt"};

/// The refinement's options as sweep_refine_options.txt holds them: a replay (--resume, a
/// shard, --merge) must plan with the options the sweep was refined with.
std::string options_text(const cal::RefineOptions& o) {
  std::vector<std::string> onsets;
  for (cal::Onset onset : o.onsets) onsets.push_back(cal::to_string(onset));
  return fmt::format(
      "ratio = {:.17g}\nmax_runs = {}\nmax_core_seconds = {:.17g}\nmax_rounds = {}\n"
      "samples_per_round = {}\nextend_factor = {:.17g}\nonsets = {}\n",
      o.ratio, o.max_runs, o.max_core_seconds, o.max_rounds, o.samples_per_round, o.extend_factor,
      fmt::join(onsets, ", "));
}

std::string file_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

/// A CSV field: quoted when it holds a comma or a quote.
std::string csv_field(const std::string& text) {
  if (text.find_first_of(",\"\n") == std::string::npos) return text;
  std::string quoted = "\"";
  for (char c : text) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
  return quoted + "\"";
}

}  // namespace

/// A finished run file as the refinement reads it: its time and, if it can be judged
/// (complete or collapsed), its regime.
struct ReadRun {
  double wall_seconds = 0.0;
  std::optional<cal::DemClassification> classified;
  std::string why_not;  ///< why it is not judged
};

/// The packings prepared in this process, by seed (node-based: pointers stay valid), and
/// the finished runs read so far, by file.
struct SweepJob::Samples {
  std::map<std::uint64_t, dem::Packing> packings;
  std::map<std::string, ReadRun> runs;
};

SweepJob::SweepJob(SweepSettings settings, const Console& console, const dem::Shard& shard,
                   SweepRole role)
    : settings_(std::move(settings)),
      console_(console),
      shard_(shard),
      samples_(std::make_unique<Samples>()) {
  const SweepSettings& s = settings_;
  require(!s.amplitudes.empty(), "dem sweep: no amplitudes given");
  require(!s.seeds.empty(), "dem sweep: no sample given");
  dem::require_distinct_amplitudes(s.amplitudes);
  if (s.refine) {
    require(s.ensemble,
            "dem sweep --refine adds samples where an ensemble splits, so it needs one: give "
            "--seeds (e.g. --seeds 1-3)");
    cal::validate(*s.refine, "dem sweep --refine");
  }
  seeds_ = s.seeds;
  for (std::uint64_t seed : s.seeds)
    for (double a : s.amplitudes) design_.push_back({seed, a, 0, "grid"});
  round_starts_ = {0};
  made_.resize(design_.size());
  made_finished_.resize(design_.size(), 0);
  attempted_.resize(design_.size(), 0);
  if (s.refine && s.refine->max_runs > 0)
    require(static_cast<std::size_t>(s.refine->max_runs) >= design_.size(),
            fmt::format("dem sweep --refine-runs {} is fewer than the first pass's {} runs "
                        "(seeds × amplitudes): allowed {} … 1000000, or leave it out",
                        s.refine->max_runs, design_.size(), design_.size()));
  if (role == SweepRole::mpi_worker) return;

  const bool merge = role == SweepRole::merge;
  io::prepare_output_folder(s.folder);
  claim_ = std::make_unique<io::OutputPlan>();
  io::OutputPlan& plan = *claim_;
  plan.input(s.scene.source);
  plan.input(s.scene.preparation.from_file);
  const bool whole = shard_.count == 1;
  if (whole)
    plan.folder(s.folder);
  else
    plan.file(s.folder, /*lock=*/false);  // named: checked, locked by the shard below
  if (merge)
    for (std::size_t k = 0; k < design_.size(); ++k) plan.input(run_path(k));
  else  // the first pass is the grid
    dem::declare_sweep_outputs(plan, s.scene, seeds_, s.ensemble, s.amplitudes, s.folder, s.csv);
  for (const char* table : kTables) plan.file((fs::path(s.folder) / table).string(), false);
  plan.claim();
  if (!whole) {
    // The shards of an array run side by side in one folder: each locks its own slice.
    fs::create_directories(s.folder);
    shard_lock_ = std::make_unique<io::OutputLock>(
        (fs::path(s.folder) / fmt::format("shard_{}_of_{}", shard_.index, shard_.count)).string());
  }
  check_refine_options(merge);
}

void SweepJob::check_refine_options(bool merge) {
  const SweepSettings& s = settings_;
  const std::string path = (fs::path(s.folder) / "sweep_refine_options.txt").string();
  const bool replay = merge || s.resume;
  std::error_code ec;
  if (replay && fs::exists(path, ec)) {
    const std::string recorded = file_text(path);
    require(s.refine.has_value(),
            fmt::format("{}: this sweep was refined; give its --refine options again to {} it "
                        "(they were:\n{})",
                        path, merge ? "merge" : "resume", recorded));
    require(recorded == options_text(*s.refine),
            fmt::format("{}: this sweep was refined with other options; the rounds made so far "
                        "follow those, so give them again:\n{}(given:\n{})",
                        path, recorded, options_text(*s.refine)));
    return;
  }
  require(!(merge && s.refine),
          fmt::format("dem sweep --merge --refine: {} is missing, so no shard refined this "
                      "sweep with these options; make the sweep with them first",
                      path));
  if (s.refine && !merge) {
    fs::create_directories(s.folder);
    io::write_text_file(path, options_text(*s.refine));
  }
}

SweepJob::~SweepJob() = default;

std::size_t SweepJob::round_begin(int round) const {
  return round < static_cast<int>(round_starts_.size())
             ? round_starts_[static_cast<std::size_t>(round)]
             : design_.size();
}

std::string SweepJob::sample_folder(std::uint64_t seed) const {
  return dem::sweep_sample_folder(settings_.folder, seed, settings_.ensemble);
}

std::string SweepJob::run_path(std::size_t k) const {
  return dem::sweep_run_path(sample_folder(design_[k].seed), design_[k].amplitude);
}

dem::Scene SweepJob::run_scene(std::size_t k) const {
  return dem::sweep_run_scene(settings_.scene, design_[k].seed, design_[k].amplitude);
}

std::vector<std::size_t> SweepJob::unfinished(std::size_t begin, std::size_t end) const {
  std::vector<std::size_t> out;
  for (std::size_t k = begin; k < end; ++k)
    if (finished_file(k).empty()) out.push_back(k);
  return out;
}

std::string SweepJob::finished_file(std::size_t k) const {
  // A run made here is what it left (a failed run beside an older finished one went under
  // .incomplete); one made elsewhere counts only as a finished run of its own scene.
  if (attempted_[k]) return made_finished_[k] ? made_[k] : std::string();
  const std::string path = run_path(k);
  return dem::resume_state(path, run_scene(k)) == dem::ResumeState::finished ? path : std::string();
}

void SweepJob::note_made(std::size_t k, const dem::SweepRun& r) {
  made_[k] = r.output;
  made_finished_[k] = !dem::interrupted(r.result) && r.output == run_path(k);
}

void SweepJob::claim_runs(std::size_t begin, std::size_t end) {
  auto plan = std::make_unique<io::OutputPlan>();
  plan->input(settings_.scene.source);
  plan->input(settings_.scene.preparation.from_file);
  for (std::size_t k = begin; k < end; ++k)
    dem::declare_run_outputs(*plan, run_path(k), run_scene(k), settings_.csv, /*lock=*/false);
  for (std::uint64_t seed : seeds_)
    if (first_run_of(seed) >= begin)  // a sample new in this round
      plan->file((fs::path(sample_folder(seed)) / "packing.h5").string(), false);
  plan->claim();
  round_claims_.push_back(std::move(plan));
}

void SweepJob::add_round(const std::vector<cal::PlannedRun>& runs,
                         const std::vector<std::uint64_t>& new_seeds) {
  const int round = static_cast<int>(round_starts_.size());
  round_starts_.push_back(design_.size());
  for (std::uint64_t seed : new_seeds) seeds_.push_back(seed);
  for (const cal::PlannedRun& r : runs) design_.push_back({r.seed, r.amplitude, round, r.reason});
  made_.resize(design_.size());
  made_finished_.resize(design_.size(), 0);
  attempted_.resize(design_.size(), 0);
}

bool SweepJob::plan_next_round() {
  if (!settings_.refine) return false;
  std::vector<cal::DemClassification> classified;
  std::vector<std::string> not_judged;
  cal::RefineState state;
  state.seeds = seeds_;
  state.round = rounds();
  for (std::size_t k = 0; k < design_.size(); ++k) {
    const std::string file = finished_file(k);
    require(!file.empty(), fmt::format("refinement: run {} ({}) is not finished", k, run_path(k)));
    auto it = samples_->runs.find(file);
    if (it == samples_->runs.end()) {
      ReadRun read;
      try {
        const cal::DemRun run = cal::load_dem_run(file);
        read.wall_seconds = run.wall_seconds;
        if (run.complete || run.collapsed)
          read.classified = cal::classify_dem_run(run);
        else
          read.why_not = fmt::format("{} stopped early ({})", file, run.status);
      } catch (const Error& e) {
        read.why_not = e.what();
      }
      it = samples_->runs.emplace(file, std::move(read)).first;
    }
    const ReadRun& read = it->second;
    if (read.classified)
      classified.push_back(*read.classified);
    else
      not_judged.push_back(read.why_not);
    state.design.push_back({design_[k].seed, design_[k].amplitude, ""});
    state.core_seconds += read.wall_seconds;
    state.longest_run_seconds = std::max(state.longest_run_seconds, read.wall_seconds);
  }
  state.runs = static_cast<int>(design_.size());
  for (const std::string& why : not_judged) console_.tell("refinement: left out: " + why);
  if (classified.empty()) {
    plan_ = cal::RefinePlan{};
    plan_->stop = cal::RefineStop::nothing;
    plan_->reason = "no run of the sweep can be judged (each stopped early or is unreadable)";
    console_.tell("refinement stops: " + plan_->reason);
    stopped_early_ = true;
    return false;
  }
  plan_ = cal::plan_refinement(cal::dem_limits(std::move(classified)), state, *settings_.refine);
  for (const cal::OnsetStatus& o : plan_->onsets)
    console_.tell(fmt::format(
        "refinement: onset of {}: {}{}", cal::to_string(o.onset), cal::onset_text(o.estimate),
        std::isfinite(o.width) ? fmt::format(" (width ×{:.3g})", o.width) : std::string()));
  if (plan_->stop != cal::RefineStop::none) {
    console_.tell(
        fmt::format("refinement stops ({}): {}", cal::to_string(plan_->stop), plan_->reason));
    return false;
  }
  console_.tell("refinement " + plan_->reason);
  add_round(plan_->runs, plan_->seeds);
  return true;
}

bool SweepJob::make_runs(std::size_t begin, std::size_t end) {
  const SweepSettings& s = settings_;
  std::vector<std::size_t> held;
  for (std::size_t k = begin; k < end; ++k)
    if (shard_.holds(k)) held.push_back(k);
  // A sample is prepared only if one of the runs here starts from it afresh; it is saved as
  // packing.h5 by whoever holds its first run of the design (one writer per file).
  std::vector<dem::SweepSample> samples;
  std::vector<char> needed, saved;
  std::map<std::uint64_t, std::size_t> index_of;
  for (std::uint64_t seed : seeds_) {
    index_of[seed] = samples.size();
    const auto prepared = samples_->packings.find(seed);
    samples.push_back({seed, prepared == samples_->packings.end() ? nullptr : &prepared->second,
                       sample_folder(seed)});
    needed.push_back(0);
    saved.push_back(0);
  }
  for (std::size_t k : held) {
    const std::size_t i = index_of[design_[k].seed];
    if (samples[i].packing) continue;
    if (!s.resume || dem::resume_state(run_path(k), run_scene(k)) == dem::ResumeState::fresh)
      needed[i] = 1;
  }
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const std::size_t first = first_run_of(samples[i].seed);
    saved[i] = needed[i] && first >= begin && first < end && shard_.holds(first);
  }
  const auto count = std::count(needed.begin(), needed.end(), 1);
  if (count > 0 && s.scene.preparation.from_file.empty())
    console_.tell(
        fmt::format("preparing {} sample(s) of {} disks (central field, then P0 = {:g} {})", count,
                    s.scene.grains.count, s.scene.loading.p0, s.scene.stress_unit()));
  std::vector<dem::Packing> made = dem::prepare_sweep_samples(
      s.scene, samples, needed, saved, s.jobs,
      [&](std::size_t i, const std::string& phase, double t, double ke) {
        if (console_.interrupted())
          throw Error("interrupted while preparing the sample; nothing was written");
        console_.update(fmt::format("prepare{}: {} t = {:.4g} {}  kinetic energy/disk = {:.3g}",
                                    s.ensemble ? fmt::format(" seed {}", samples[i].seed) : "",
                                    phase, t, s.scene.time_unit(), ke));
      });
  console_.done();
  for (std::size_t i = 0; i < samples.size(); ++i) {
    if (!needed[i]) {  // prepare_sweep_samples left it null: the one prepared earlier, if any
      const auto prepared = samples_->packings.find(samples[i].seed);
      samples[i].packing = prepared == samples_->packings.end() ? nullptr : &prepared->second;
      continue;
    }
    const dem::PreparationReport& r = made[i].report;
    console_.tell(fmt::format("sample (seed {}) {}: packing fraction {:.4f}, coordination {:.3f}",
                              samples[i].seed, r.source, r.packing_fraction,
                              r.coordination_number));
    samples[i].packing =
        &samples_->packings.emplace(samples[i].seed, std::move(made[i])).first->second;
  }

  std::vector<dem::SweepPoint> points;
  for (std::size_t k : held) {
    points.push_back({index_of[design_[k].seed], design_[k].amplitude});
    attempted_[k] = 1;  // an interrupt may keep it from starting: then nothing of it counts
  }
  const auto runs = dem::run_sweep_points(
      s.scene, samples, points, s.jobs, s.csv,
      [&](std::size_t h, const dem::CycleProgress& p) {
        const DesignRun& r = design_[held[h]];
        console_.update(fmt::format("{}amplitude {:.4g}: {}",
                                    s.ensemble ? fmt::format("seed {} ", r.seed) : std::string(),
                                    r.amplitude, cycle_progress_line(p)));
        if (s.after_cycle) s.after_cycle(p.cycle);
      },
      console_.interrupt, s.resume);
  console_.done();
  bool interrupted = false;
  for (std::size_t h = 0; h < runs.size(); ++h) {
    const dem::SweepRun& r = runs[h];
    if (r.output.empty()) {
      console_.tell(
          fmt::format("seed {}, Δσ = {:g}: not started (interrupted)", r.seed, r.amplitude));
      interrupted = true;
      continue;
    }
    note_made(held[h], r);
    if (r.skipped) {
      console_.tell(fmt::format("{} is a finished run; skipped", r.output));
      if (!dem::finished(r.result)) {
        console_.tell(fmt::format("{} stopped early ({})", r.output, r.result.status));
        stopped_early_ = true;
      }
      continue;
    }
    if (r.resumed_after > 0)
      console_.tell(fmt::format("{} resumed after cycle {}", r.output, r.resumed_after));
    describe_run(r);
    if (dem::interrupted(r.result)) interrupted = true;
  }
  return !interrupted && !console_.interrupted();
}

std::size_t SweepJob::first_run_of(std::uint64_t seed) const {
  const auto first = std::find_if(design_.begin(), design_.end(),
                                  [&](const DesignRun& r) { return r.seed == seed; });
  return static_cast<std::size_t>(first - design_.begin());
}

dem::Scene SweepJob::sample_scene(std::uint64_t seed) const {
  return dem::sweep_sample_scene(settings_.scene, seed, seeds_.size());
}

dem::SweepRun SweepJob::make_run(std::size_t k, std::mutex& hdf5_mutex) {
  const SweepSettings& s = settings_;
  const DesignRun& d = design_[k];
  attempted_[k] = 1;
  dem::SweepSample sample{d.seed, nullptr, sample_folder(d.seed)};
  fs::create_directories(sample.folder);
  const bool fresh =
      !s.resume || dem::resume_state(run_path(k), run_scene(k)) == dem::ResumeState::fresh;
  if (fresh) {
    auto it = samples_->packings.find(d.seed);
    if (it == samples_->packings.end()) {
      // One sample at a time here, prepared with the scene every form prepares it with.
      dem::Packing packing = dem::make_sample(
          sample_scene(d.seed), [&](const std::string& phase, double t, double ke) {
            if (console_.interrupted()) throw Error("interrupted while preparing a sample");
            console_.update(
                fmt::format("prepare seed {}: {} t = {:.4g}  kinetic energy/disk = "
                            "{:.3g}",
                            d.seed, phase, t, ke));
          });
      it = samples_->packings.emplace(d.seed, std::move(packing)).first;
    }
    if (first_run_of(d.seed) == k && it->second.report.source == "prepared") {
      std::lock_guard lock(hdf5_mutex);
      dem::save_packing((fs::path(sample.folder) / "packing.h5").string(), it->second,
                        sample_scene(d.seed));
    }
    sample.packing = &it->second;
  }
  dem::SweepRun r = dem::run_sweep_run(
      s.scene, sample, d.amplitude, s.csv,
      [&](const dem::CycleProgress& p) {
        console_.update(fmt::format("seed {} amplitude {:.4g}: cycle {}/{}  gamma = {:.6g}", d.seed,
                                    d.amplitude, p.cycle, p.cycles, p.gamma));
        if (s.after_cycle) s.after_cycle(p.cycle);
      },
      console_.interrupt, s.resume, hdf5_mutex);
  console_.done();
  note_made(k, r);
  if (r.skipped) {
    console_.tell(fmt::format("{} is a finished run; skipped", r.output));
    if (!dem::finished(r.result)) stopped_early_ = true;
  } else {
    if (r.resumed_after > 0)
      console_.tell(fmt::format("{} resumed after cycle {}", r.output, r.resumed_after));
    describe_run(r);
  }
  return r;
}

void SweepJob::describe_run(const dem::SweepRun& run) {
  if (!dem::finished(run.result) && !dem::interrupted(run.result)) stopped_early_ = true;
  tell_run_result(console_, run.result, run.output);
}

void tell_run_result(const Console& console, const dem::RunResult& r, const std::string& path) {
  console.tell(fmt::format("{} after {} cycles in {}; wrote {}", r.status, r.cycles_done,
                           format_duration(r.wall_seconds), path));
  if (!dem::finished(r) && path.find(".incomplete") != std::string::npos)
    console.tell("the finished run beside it is kept: a stopped run never replaces a finished one");
  // A collapse ends in flow: dynamic anyway.
  if (r.quasi_static.judged && !r.quasi_static.quasi_static && !r.collapsed)
    console.tell(fmt::format(
        "warning: the loops of {} are rate-dependent ({}); a longer loading.period makes them "
        "quasi-static (`shakedown dem converge` finds one)",
        path, r.quasi_static.summary));
  if (!r.complete && !r.collapsed)
    console.tell("the output is marked incomplete (/meta complete = 0)");
}

SweepOutcome SweepJob::run() {
  SweepOutcome out;
  const SweepSettings& s = settings_;
  if (shard_.count == 1)
    console_.tell(fmt::format("sweeping {} amplitudes on {} sample(s), {} runs at a time{}",
                              s.amplitudes.size(), s.seeds.size(), s.jobs,
                              s.refine
                                  ? fmt::format(", then refining to a factor {:g}", s.refine->ratio)
                                  : std::string()));
  else
    console_.tell(
        fmt::format("shard {}/{}: the runs k = {}, {} + {}, … of {} (k mod {} = {}), {} at a time",
                    shard_.index, shard_.count, shard_.index, shard_.index, shard_.count,
                    design_.size(), shard_.count, shard_.index, s.jobs));
  for (int round = 0;; ++round) {
    const std::size_t begin = round_begin(round), end = design_.size();
    if (round > 0) claim_runs(begin, end);
    if (!make_runs(begin, end)) {
      out.interrupted = true;
      break;
    }
    if (!s.refine) break;
    const std::vector<std::size_t> left = unfinished(begin, end);
    if (!left.empty() && shard_.count > 1) {
      console_.tell(fmt::format(
          "shard {}/{}: round {} made; {} of its {} runs are not finished (other shards'), so "
          "the next round cannot be planned yet: once every shard has made round {}, run the "
          "shards again with --resume to go on",
          shard_.index, shard_.count, round, left.size(), end - begin, round));
      out.waiting = true;
      break;
    }
    if (!left.empty()) {
      console_.tell(fmt::format(
          "the refinement stops: {} run(s) of round {} did not finish under their names ({} "
          "first; see its status)",
          left.size(), round, run_path(left.front())));
      stopped_early_ = true;
      break;
    }
    if (!plan_next_round()) break;
  }
  out.rounds = rounds();
  out.stop = plan_;
  out.stopped_early = stopped_early_;
  if (shard_.count > 1) {
    if (!out.waiting && !out.interrupted)
      console_.tell(fmt::format(
          "shard {}/{} done; once every shard is, the same command with --merge instead of "
          "--shard writes {}/sweep_summary.csv",
          shard_.index, shard_.count, s.folder));
    return out;
  }
  write_tables(out.interrupted);
  out.written = true;
  return out;
}

SweepOutcome SweepJob::merge() {
  SweepOutcome out;
  for (int round = 0;; ++round) {
    const std::size_t begin = round_begin(round), end = design_.size();
    std::vector<std::string> missing;
    for (std::size_t k : unfinished(begin, end))
      missing.push_back(fmt::format("{} (run {})", run_path(k), k));
    const std::size_t missing_count = missing.size();
    if (missing_count > 8) {  // the first ones say enough
      missing.resize(8);
      missing.push_back(fmt::format("and {} more", missing_count - 8));
    }
    if (missing_count > 0)
      throw Error(fmt::format(
          "dem sweep --merge: {} of {} runs{} are not finished: {}; nothing was written. Run k "
          "is made by the shard k mod n (--shard (k mod n)/n): run the shards that hold them, "
          "or finish the sweep with --resume",
          missing_count, end - begin,
          round > 0 ? fmt::format(" of refinement round {}", round) : std::string(),
          fmt::join(missing, ", ")));
    if (!plan_next_round()) break;
  }
  console_.tell(fmt::format("merging the {} runs of {}", design_.size(), settings_.folder));
  write_tables();
  out.written = true;
  out.rounds = rounds();
  out.stop = plan_;
  return out;
}

void SweepJob::write_tables(bool interrupted) {
  const SweepSettings& s = settings_;
  const auto in_folder = [&](const char* name) { return (fs::path(s.folder) / name).string(); };
  // Every run that started, in design order: what it left here (an interrupted run its
  // partial file), or a finished run of its scene made elsewhere (a shard, a rank).
  std::vector<std::vector<double>> rows;
  std::vector<std::string> finished;
  std::string design_csv = "run [1],round [1],seed [1],amplitude [1],file [-],reason [-]\n";
  for (std::size_t k = 0; k < design_.size(); ++k) {
    const std::string path = run_path(k);
    const std::string file = !made_[k].empty() ? made_[k] : finished_file(k);
    design_csv += fmt::format(
        "{},{},{},{:.17g},{},{}\n", k, design_[k].round, design_[k].seed, design_[k].amplitude,
        csv_field(fs::relative(path, s.folder).string()), csv_field(design_[k].reason));
    if (file.empty()) continue;
    dem::SweepRun r;
    r.seed = design_[k].seed;
    r.amplitude = design_[k].amplitude;
    r.output = file;
    r.result = dem::read_run(file);
    rows.push_back(dem::sweep_summary_row(r));
    if (file == path && dem::finished(r.result)) finished.push_back(path);
  }
  io::write_csv(in_folder("sweep_summary.csv"), dem::sweep_summary_table(rows));
  console_.tell("wrote " + in_folder("sweep_summary.csv"));
  io::write_text_file(in_folder("sweep_design.csv"), design_csv);
  console_.tell("wrote " + in_folder("sweep_design.csv"));
  std::vector<cal::DemRun> runs;
  for (const std::string& file : finished) runs.push_back(cal::load_dem_run(file));
  std::optional<cal::DemLimits> limits;
  if (!runs.empty()) {
    // The onsets over every run: the bracket and the estimate (calibration/onset_estimate).
    // A run the rules cannot judge leaves the tables without onsets, not the sweep
    // without its summary.
    try {
      limits = cal::dem_limits(runs);
    } catch (const Error& e) {
      console_.tell(fmt::format("warning: no onsets ({}): {} is not written", e.what(),
                                in_folder("sweep_limits.csv")));
    }
  }
  if (!limits) {  // an earlier sweep's onsets would read as this one's
    std::error_code ignored;
    fs::remove(in_folder("sweep_limits.csv"), ignored);
  }
  if (limits) {
    io::write_text_file(in_folder("sweep_limits.csv"), cal::limits_csv(*limits));
    for (const cal::AmplitudeInterval& iv : limits->limits)
      console_.print(fmt::format("onset of {:<21} bracket ({:.4g}, {:.4g}]  Δσ₅₀ {}", iv.name,
                                 iv.low, iv.high, cal::onset_text(iv.estimate)));
    console_.tell("wrote " + in_folder("sweep_limits.csv"));
  }
  if (plan_) write_refinement_json(interrupted);
  if (!s.ensemble) return;
  // The ensemble: mean and spread per amplitude over the seeds, and the regime counts.
  const Table table = cal::ensemble_summary(runs, limits.value_or(cal::DemLimits{}));
  io::write_csv(in_folder("sweep_ensemble.csv"), table);
  console_.print(fmt::format("{:>10} {:>7} {:>22} {:>22} {:>20} {:>6} {}", "amplitude", "samples",
                             "gamma_final mean±std", "rate_late mean±std", "Lambda_late mean±std",
                             "q-s", "regimes (visc/plast/ratch/coll)"));
  for (std::size_t k = 0; k < table.rows(); ++k) {
    auto v = [&](const char* name) { return table.values(name)[k]; };
    console_.print(fmt::format(
        "{:10.4g} {:7.0f} {:11.4g} ± {:<8.2g} {:11.4g} ± {:<8.2g} {:9.4g} ± {:<8.2g} {:6.0f} "
        "{:.0f}/{:.0f}/{:.0f}/{:.0f}",
        v("amplitude"), v("samples"), v("gamma_final_mean"), v("gamma_final_std"),
        v("rate_late_mean"), v("rate_late_std"), v("Lambda_late_mean"), v("Lambda_late_std"),
        v("quasi_static_runs"), v("viscous_shakedown"), v("plastic_shakedown"), v("ratcheting"),
        v("incremental_collapse")));
  }
  console_.tell("wrote " + in_folder("sweep_ensemble.csv"));
}

void SweepJob::write_refinement_json(bool interrupted) const {
  const cal::RefineOptions& o = *settings_.refine;
  nlohmann::ordered_json j;
  j["ratio"] = o.ratio;
  j["max_runs"] = o.max_runs;
  j["max_core_seconds"] = o.max_core_seconds;
  j["max_rounds"] = o.max_rounds;
  j["samples_per_round"] = o.samples_per_round;
  const bool going_on = plan_->stop == cal::RefineStop::none;
  j["stop"] = interrupted && going_on ? std::string("interrupted") : cal::to_string(plan_->stop);
  j["reason"] = interrupted && going_on
                    ? fmt::format("interrupted in round {}; --resume goes on", rounds())
                    : plan_->reason;
  j["rounds"] = rounds();
  j["runs"] = design_.size();
  j["samples"] = seeds_.size();
  nlohmann::ordered_json onsets = nlohmann::ordered_json::array();
  for (const cal::OnsetStatus& s : plan_->onsets) {
    const auto number = [](double x) {
      return std::isfinite(x) ? nlohmann::ordered_json(x) : nlohmann::ordered_json(nullptr);
    };
    onsets.push_back({{"onset", cal::to_string(s.onset)},
                      {"placement", cal::to_string(s.estimate.placement)},
                      {"median", number(s.estimate.median)},
                      {"low", number(s.estimate.low)},
                      {"high", number(s.estimate.high)},
                      {"width", number(s.width)},
                      {"narrow", s.narrow},
                      {"text", cal::onset_text(s.estimate)}});
  }
  j["onsets"] = onsets;
  const std::string path = (fs::path(settings_.folder) / "sweep_refinement.json").string();
  io::write_text_file(path, j.dump(2) + "\n");
  console_.tell("wrote " + path);
}

bool started_by_mpi_launcher() {
  // The world size as Open MPI's mpirun (OMPI_COMM_WORLD_SIZE) and PMI launchers (MPICH's
  // Hydra, Slurm's srun --mpi=pmi2: PMI_SIZE) give it to each rank.
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE"}) {
    const char* value = std::getenv(name);
    if (value && std::atoi(value) > 1) return true;
  }
  return false;
}

}  // namespace shakedown::pipeline
