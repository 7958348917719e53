#include "dem/protocols/biaxial.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <optional>

#include <fmt/format.h>

#include "common/cycle_measures.hpp"
#include "common/cyclic_load.hpp"
#include "common/dem_run_file.hpp"
#include "common/error.hpp"
#include "common/hdf5_io.hpp"
#include "common/version.hpp"
#include "dem/io/paraview.hpp"
#include "dem/protocols/quasi_static.hpp"

namespace shakedown::dem {

namespace {

// ---- the columns of /history and /cycles ----------------------------------------------------
// Each table's columns are one list of (name, unit, description, value): the list sets both
// the table's column order and the order in which a row's values are written.

/// What a column's unit is, in the scene's unit system.
enum class Unit { one, stress, length, time, energy };

std::string unit_label(const Scene& s, Unit unit) {
  switch (unit) {
    case Unit::stress:
      return s.stress_unit();
    case Unit::length:
      return s.length_unit();
    case Unit::time:
      return s.time_unit();
    case Unit::energy:
      return s.energy_unit();
    case Unit::one:
      break;
  }
  return "1";
}

/// A column of a table whose rows are the values of a `Row` struct.
template <class Row>
struct ColumnOf {
  const char* name;
  Unit unit;
  const char* description;
  double Row::*value;
};

template <class Row, std::size_t N>
void add_columns(Table& table, const Scene& s, const std::array<ColumnOf<Row>, N>& columns) {
  for (const ColumnOf<Row>& c : columns)
    table.add_column(c.name, unit_label(s, c.unit), c.description);
}

template <class Row, std::size_t N>
void append_values(std::vector<double>& row, const Row& values,
                   const std::array<ColumnOf<Row>, N>& columns) {
  for (const ColumnOf<Row>& c : columns) row.push_back(values.*c.value);
}

/// One /history row: the state at a sample time (compression positive).
struct HistorySample {
  double t, sigma1, sigma2, sigma1_internal, sigma2_internal, sigma12_internal, Lx, Ly, eps1, eps2,
      eps_v, gamma, p, q, kinetic_energy, contacts, sliding_contacts;
  // The energy ledger's columns (output.energy_ledger).
  double elastic_energy, wall_work, frictional_dissipation, viscous_dissipation;
};

using HistoryColumn = ColumnOf<HistorySample>;
constexpr std::array<HistoryColumn, 17> kHistoryColumns{{
    {"t", Unit::time, "time since the start of cyclic loading", &HistorySample::t},
    {"sigma1", Unit::stress, "applied stress on the walls normal to x (compression positive)",
     &HistorySample::sigma1},
    {"sigma2", Unit::stress, "applied stress on the walls normal to y (compression positive)",
     &HistorySample::sigma2},
    {"sigma1_internal", Unit::stress,
     "Love-Weber stress xx from all contacts (compression positive)",
     &HistorySample::sigma1_internal},
    {"sigma2_internal", Unit::stress,
     "Love-Weber stress yy from all contacts (compression positive)",
     &HistorySample::sigma2_internal},
    {"sigma12_internal", Unit::stress, "Love-Weber shear stress xy (symmetric part)",
     &HistorySample::sigma12_internal},
    {"Lx", Unit::length, "wall box width", &HistorySample::Lx},
    {"Ly", Unit::length, "wall box height", &HistorySample::Ly},
    {"eps1", Unit::one, "strain (Lx0 - Lx)/Lx0, compression positive", &HistorySample::eps1},
    {"eps2", Unit::one, "strain (Ly0 - Ly)/Ly0, compression positive", &HistorySample::eps2},
    {"eps_v", Unit::one, "volumetric strain eps1 + eps2, compaction positive",
     &HistorySample::eps_v},
    {"gamma", Unit::one, "deviatoric strain eps2 - eps1", &HistorySample::gamma},
    {"p", Unit::stress, "mean applied stress (sigma1 + sigma2)/2", &HistorySample::p},
    {"q", Unit::stress, "applied deviatoric stress (sigma2 - sigma1)/2", &HistorySample::q},
    {"kinetic_energy", Unit::energy, "kinetic energy of disks and walls",
     &HistorySample::kinetic_energy},
    {"contacts", Unit::one, "disk-disk contacts", &HistorySample::contacts},
    {"sliding_contacts", Unit::one, "disk-disk contacts at the Coulomb limit",
     &HistorySample::sliding_contacts},
}};
constexpr std::array<HistoryColumn, 4> kHistoryLedgerColumns{{
    {"elastic_energy", Unit::energy, "energy stored in contact springs (normal, tangential, walls)",
     &HistorySample::elastic_energy},
    {"wall_work", Unit::energy, "cumulative work of the applied stresses on the walls",
     &HistorySample::wall_work},
    {"frictional_dissipation", Unit::energy, "cumulative Coulomb sliding dissipation",
     &HistorySample::frictional_dissipation},
    {"viscous_dissipation", Unit::energy, "cumulative viscous (damping) dissipation",
     &HistorySample::viscous_dissipation},
}};

/// The DEM's own per-cycle columns after the shared ones (common/cycle_measures.hpp): the
/// contact network over the cycle and at its end.
struct CycleContacts {
  double sliding_fraction_max, contacts, contacts_made, contacts_broken, packing_fraction,
      coordination_number;
};
constexpr std::array<ColumnOf<CycleContacts>, 6> kCycleContactColumns{{
    {"sliding_fraction_max", Unit::one, "n_s: max over the cycle of sliding/contacts",
     &CycleContacts::sliding_fraction_max},
    {"contacts", Unit::one, "disk-disk contacts at the end of the cycle", &CycleContacts::contacts},
    {"contacts_made", Unit::one, "contacts created during the cycle",
     &CycleContacts::contacts_made},
    {"contacts_broken", Unit::one, "contacts opened during the cycle",
     &CycleContacts::contacts_broken},
    {"packing_fraction", Unit::one, "disk area / wall box area at the end",
     &CycleContacts::packing_fraction},
    {"coordination_number", Unit::one, "(2 disk-disk + disk-wall contacts) / disks",
     &CycleContacts::coordination_number},
}};

/// The energy ledger over one cycle (output.energy_ledger), per unit thickness.
struct CycleEnergy {
  double wall_work, kinetic_energy_change, elastic_energy_change, frictional_dissipation,
      viscous_dissipation, ledger_residual, micro_dissipation;
};
constexpr std::array<ColumnOf<CycleEnergy>, 7> kCycleEnergyColumns{{
    {"wall_work", Unit::energy, "work of the applied stresses during the cycle",
     &CycleEnergy::wall_work},
    {"kinetic_energy_change", Unit::energy, "change of kinetic energy over the cycle",
     &CycleEnergy::kinetic_energy_change},
    {"elastic_energy_change", Unit::energy, "change of stored elastic energy over the cycle",
     &CycleEnergy::elastic_energy_change},
    {"frictional_dissipation", Unit::energy, "Coulomb sliding dissipation during the cycle",
     &CycleEnergy::frictional_dissipation},
    {"viscous_dissipation", Unit::energy, "viscous dissipation during the cycle",
     &CycleEnergy::viscous_dissipation},
    {"ledger_residual", Unit::energy,
     "wall_work - kinetic_change - elastic_change - frictional - viscous",
     &CycleEnergy::ledger_residual},
    {"micro_dissipation", Unit::stress, "(frictional + viscous) / (Lx0 Ly0)",
     &CycleEnergy::micro_dissipation},
}};

Table make_history_table(const Scene& s) {
  Table h("history", "time history of the cyclic biaxial test, sampled " +
                         std::to_string(s.output.samples_per_cycle) + " times per cycle");
  add_columns(h, s, kHistoryColumns);
  if (s.output.energy_ledger) add_columns(h, s, kHistoryLedgerColumns);
  return h;
}

Table make_cycle_table(const Scene& s) {
  Table c("cycles", "per-cycle measures of the cyclic biaxial test (cycle N: (N-1) t0 .. N t0)");
  add_cycle_columns(c, s.stress_unit(), s.time_unit());
  add_columns(c, s, kCycleContactColumns);
  CycleDiagnostics::add_columns(c);
  if (s.output.energy_ledger) add_columns(c, s, kCycleEnergyColumns);
  return c;
}

Snapshot take_snapshot(const System& sys, int cycle, double time) {
  Snapshot snap;
  snap.cycle = cycle;
  snap.time = time;
  const Particles& p = sys.particles();
  snap.x = p.x;
  snap.y = p.y;
  snap.vx = p.vx;
  snap.vy = p.vy;
  snap.w = p.w;
  snap.radius = p.radius;
  snap.id = p.id;
  const PairList& q = sys.pairs();
  for (std::size_t k = 0; k < q.size(); ++k) {
    if (!q.touching[k]) continue;
    snap.contact_i.push_back(p.id[q.first[k]]);
    snap.contact_j.push_back(p.id[q.second[k]]);
    const ContactForce f = sys.contact_force(k);
    snap.contact_fx.push_back(f.fx);
    snap.contact_fy.push_back(f.fy);
    snap.contact_fn.push_back(f.normal);
    snap.contact_ft.push_back(f.tangential);
    snap.contact_sliding.push_back(f.sliding ? 1 : 0);
  }
  return snap;
}

// ---- the cyclic test, step by step ----------------------------------------------------------

/// What the steps of one cycle accumulated and how they ended. The loop integrals are
/// trapezoidal sums over every time step [stress].
struct CycleSteps {
  double loop_dissipation = 0.0;        ///< ∮ q dγ
  double loop_dissipation_total = 0.0;  ///< ∮ (p dε_v + q dγ)
  double loading_work = 0.0;            ///< ∫ q dγ over the rising half
  double gamma = 0.0, eps_v = 0.0;      ///< at the last step taken
  double gamma_max = 0.0;               ///< largest γ within the cycle
  std::int64_t steps = 0;               ///< steps taken in the cycle
  bool interrupted = false;             ///< options.interrupt was set at a sample
  bool collapsing = false;              ///< |γ| or |ε_v| passed loading.collapse_strain
};

/// What a cycle's measures are taken against, carried from the end of the previous closed
/// cycle (and kept by a checkpoint).
struct CycleCarry {
  double gamma_prev = 0.0, eps_v_prev = 0.0;
  double kinetic_start = 0.0, elastic_start = 0.0;
  EnergyLedger ledger_start;
};

/// One run of run_cyclic_test: the set-up (or the resumed state), then cycle after cycle of
/// steps, each closed into a /cycles row, with snapshots, checkpoints and progress between.
class CyclicTest {
 public:
  CyclicTest(System& system, const Scene& scene, const RunOptions& options)
      : system_(system),
        scene_(scene),
        options_(options),
        resume_(options.resume),
        wall_start_(std::chrono::steady_clock::now() -
                    std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                        std::chrono::duration<double>(resume_ ? resume_->wall_seconds : 0.0))),
        dt_(system.dt()),
        steps_per_cycle_(std::llround(scene.loading.period / dt_)),
        steps_per_sample_(
            std::max<std::int64_t>(1, steps_per_cycle_ / scene.output.samples_per_cycle)),
        ledger_(scene.output.energy_ledger),
        cyclic_{scene.loading.p0, scene.loading.amplitude, scene.loading.period,
                resume_ ? resume_->t_start : system.time()} {
    result_.history = make_history_table(scene);
    result_.cycles = make_cycle_table(scene);
    set_up_time_step();
    apply_cyclic_load();
    start_or_resume();
    diagnostics_.emplace(steps_per_cycle_, 2.0 * mean_radius(), scene.grains.density);
  }

  /// Runs the remaining cycles; the result says how the run ended.
  RunResult run() {
    if (!resume_) sample(0.0);
    result_.status = "complete";
    try {
      for (int cycle = first_cycle_; cycle <= scene_.loading.cycles; ++cycle) {
        const CycleSteps steps = run_steps(cycle);
        if (steps.interrupted) {
          result_.status = "interrupted at cycle " + std::to_string(cycle);
          result_.complete = false;
          return finish();
        }
        if (steps.collapsing) {
          end_in_collapse(cycle, steps);
          break;
        }
        const double lambda = close_cycle(cycle, steps);
        if (scene_.output.snapshot_every_cycles > 0 &&
            cycle % scene_.output.snapshot_every_cycles == 0)
          result_.snapshots.push_back(take_snapshot(system_, cycle, system_.time() - t_start()));
        if (options_.checkpoint && options_.checkpoint_every > 0 &&
            cycle % options_.checkpoint_every == 0 && cycle < scene_.loading.cycles)
          options_.checkpoint(checkpoint(cycle));
        if (options_.progress) report_progress(cycle, steps.gamma, lambda);
      }
      result_.complete = !result_.collapsed;
    } catch (const NumericalFailure& failure) {
      result_.complete = false;
      result_.status = std::string("numerical failure: ") + failure.what();
    }
    return finish();
  }

 private:
  [[nodiscard]] double t_start() const { return cyclic_.t_start; }
  [[nodiscard]] double elapsed_seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start_).count();
  }

  void set_up_time_step() {
    const auto& radius = system_.particles().radius;
    result_.time_step.dt = dt_;
    result_.time_step.shortest_period = shortest_contact_period(
        scene_, *std::min_element(radius.begin(), radius.end()), system_.right_wall().mass);
    result_.time_step.factor = dt_ / result_.time_step.shortest_period;
    result_.steps_per_cycle = steps_per_cycle_;
  }

  /// The walls follow the cyclic load; the preparation's central field is off.
  void apply_cyclic_load() {
    const CyclicLoad cyclic = cyclic_;
    system_.sigma1_of_t = [cyclic](double t) { return cyclic.sigma1(t); };
    system_.sigma2_of_t = [cyclic](double t) { return cyclic.sigma2(t); };
    system_.field_of_t = nullptr;
  }

  /// The carried state at the start of loading, or the checkpoint's.
  void start_or_resume() {
    area0_ = system_.width0() * system_.height0();
    carry_.kinetic_start = system_.kinetic_energy();
    carry_.elastic_start = ledger_ ? system_.elastic_energy() : 0.0;
    carry_.ledger_start = system_.ledger();
    result_.preparation = options_.preparation;
    if (!resume_) return;
    require(resume_->cycles_done >= 0 && resume_->cycles_done <= scene_.loading.cycles &&
                resume_->history.columns().size() == result_.history.columns().size() &&
                resume_->cycles.columns().size() == result_.cycles.columns().size() &&
                static_cast<int>(resume_->cycles.rows()) == resume_->cycles_done,
            "a checkpoint does not fit the scene's run (cycles or table columns differ)");
    carry_.gamma_prev = resume_->gamma_prev;
    carry_.eps_v_prev = resume_->eps_v_prev;
    carry_.kinetic_start = resume_->kinetic_start;
    carry_.elastic_start = resume_->elastic_start;
    carry_.ledger_start = resume_->ledger_start;
    result_.history = resume_->history;
    result_.cycles = resume_->cycles;
    result_.snapshots = resume_->snapshots;
    result_.cycles_done = resume_->cycles_done;
    result_.preparation = resume_->preparation;
    first_cycle_ = resume_->cycles_done + 1;
  }

  [[nodiscard]] double mean_radius() const {
    double sum = 0.0;
    for (double r : system_.particles().radius) sum += r;
    return sum / static_cast<double>(system_.particles().size());
  }

  /// Appends a /history row for the current state, `t_rel` after the start of loading.
  void sample(double t_rel) {
    const double p0 = scene_.loading.p0;
    const double e1 = system_.strain1(), e2 = system_.strain2();
    const double q = cyclic_.q(system_.time());
    const ContactMeasures contacts = system_.contact_measures();
    const std::array<double, 3>& s = contacts.stress;
    const double kinetic = system_.kinetic_energy(), elastic = contacts.elastic_energy;
    diagnostics_->add_sample(system_.time(), e2 - e1, p0 + q, kinetic, elastic);
    HistorySample h{};
    h.t = t_rel;
    h.sigma1 = p0;
    h.sigma2 = p0 + 2.0 * q;
    h.sigma1_internal = s[0];
    h.sigma2_internal = s[1];
    h.sigma12_internal = s[2];
    h.Lx = system_.width();
    h.Ly = system_.height();
    h.eps1 = e1;
    h.eps2 = e2;
    h.eps_v = e1 + e2;
    h.gamma = e2 - e1;
    h.p = p0 + q;
    h.q = q;
    h.kinetic_energy = kinetic;
    h.contacts = static_cast<double>(system_.counters().contacts);
    h.sliding_contacts = static_cast<double>(system_.counters().sliding);
    std::vector<double> row;
    append_values(row, h, kHistoryColumns);
    if (ledger_) {
      h.elastic_energy = elastic;
      h.wall_work = system_.ledger().wall_work;
      h.frictional_dissipation = system_.ledger().frictional_dissipation;
      h.viscous_dissipation = system_.ledger().viscous_dissipation;
      append_values(row, h, kHistoryLedgerColumns);
    }
    result_.history.append_row(row);
  }

  /// The time steps of cycle `cycle`: the loop integrals at every step, a /history row every
  /// steps_per_sample_ steps. Stops early at the collapse strain or an interrupt.
  CycleSteps run_steps(int cycle) {
    const double p0 = scene_.loading.p0, t0 = scene_.loading.period;
    const double cap = scene_.loading.collapse_strain;
    system_.reset_counters();
    CycleSteps c;
    c.gamma = system_.strain2() - system_.strain1();
    c.eps_v = system_.strain1() + system_.strain2();
    double q_old = cyclic_.q(system_.time());
    c.gamma_max = c.gamma;
    diagnostics_->start_cycle(system_.time(), c.gamma);
    system_.advance(steps_per_cycle_, [&]() {
      ++c.steps;
      const double gamma = system_.strain2() - system_.strain1();
      const double epsv = system_.strain1() + system_.strain2();
      const double q = cyclic_.q(system_.time());
      const double dw = 0.5 * (q + q_old) * (gamma - c.gamma);
      c.loop_dissipation += dw;
      c.loop_dissipation_total += dw + (p0 + 0.5 * (q + q_old)) * (epsv - c.eps_v);
      if (2 * c.steps <= steps_per_cycle_) c.loading_work += dw;
      c.gamma_max = std::max(c.gamma_max, gamma);
      diagnostics_->add_step(gamma);
      c.gamma = gamma;
      c.eps_v = epsv;
      q_old = q;
      // The cap is checked at every step, not at the end of the cycle: a flowing sample
      // covers many times the cap within one cycle (γ = 2.64 with a cap of 0.2).
      if (std::abs(gamma) > cap || std::abs(epsv) > cap) {
        c.collapsing = true;
        return false;
      }
      if (c.steps % steps_per_sample_ != 0) return true;
      sample(static_cast<double>(cycle - 1) * t0 + static_cast<double>(c.steps) * dt_);
      c.interrupted = options_.interrupt && options_.interrupt->load(std::memory_order_relaxed);
      return !c.interrupted;
    });
    return c;
  }

  /// The history ends where the cap was passed; the cycle is not closed, so it has no row
  /// in /cycles (cycles_done counts the closed ones).
  void end_in_collapse(int cycle, const CycleSteps& steps) {
    const double t_in_cycle = static_cast<double>(steps.steps) * dt_;
    sample(static_cast<double>(cycle - 1) * scene_.loading.period + t_in_cycle);
    result_.collapsed = true;
    result_.status = fmt::format(
        "incremental collapse during cycle {} (t = {:.6g} {} into it): |gamma| = {:.4g}, "
        "|eps_v| = {:.4g} beyond loading.collapse_strain = {:g}",
        cycle, t_in_cycle, scene_.time_unit(), std::abs(steps.gamma), std::abs(steps.eps_v),
        scene_.loading.collapse_strain);
  }

  /// Appends cycle `cycle`'s /cycles row and carries its end state to the next; returns
  /// its Λ_N.
  double close_cycle(int cycle, const CycleSteps& steps) {
    CycleMeasures measures;
    measures.cycle = cycle;
    measures.t_end = system_.time() - t_start();
    measures.gamma = steps.gamma;
    measures.eps_v = steps.eps_v;
    measures.gamma_max = steps.gamma_max;
    measures.q_range = 0.5 * scene_.loading.p0 * scene_.loading.amplitude;
    measures.loop_dissipation = steps.loop_dissipation;
    measures.loop_dissipation_total = steps.loop_dissipation_total;
    measures.loading_work = steps.loading_work;
    std::vector<double> row = cycle_row(measures, carry_.gamma_prev, carry_.eps_v_prev);
    const double lambda = cycle_value(row, CycleColumn::Lambda);
    const StepCounters& counters = system_.counters();
    const CycleContacts contacts{
        counters.max_sliding_fraction,      static_cast<double>(counters.contacts),
        static_cast<double>(counters.made), static_cast<double>(counters.broken),
        system_.packing_fraction(),         system_.coordination_number()};
    append_values(row, contacts, kCycleContactColumns);
    const std::vector<double> diagnosed = diagnostics_->finish();
    row.insert(row.end(), diagnosed.begin(), diagnosed.end());
    if (ledger_) append_values(row, close_energy_ledger(), kCycleEnergyColumns);
    result_.cycles.append_row(row);
    result_.cycles_done = cycle;
    carry_.gamma_prev = steps.gamma;
    carry_.eps_v_prev = steps.eps_v;
    return lambda;
  }

  /// The ledger's changes over the cycle just ended; its end becomes the next one's start.
  CycleEnergy close_energy_ledger() {
    const double kinetic = system_.kinetic_energy(), elastic = system_.elastic_energy();
    const EnergyLedger& now = system_.ledger();
    const EnergyLedger& start = carry_.ledger_start;
    const double work = now.wall_work - start.wall_work;
    const double fric = now.frictional_dissipation - start.frictional_dissipation;
    const double visc = now.viscous_dissipation - start.viscous_dissipation;
    const double dk = kinetic - carry_.kinetic_start, de = elastic - carry_.elastic_start;
    const CycleEnergy energy{
        work, dk, de, fric, visc, work - dk - de - fric - visc, (fric + visc) / area0_};
    carry_.kinetic_start = kinetic;
    carry_.elastic_start = elastic;
    carry_.ledger_start = now;
    return energy;
  }

  /// All the run needs to continue after cycle `cycle` exactly.
  [[nodiscard]] RunCheckpoint checkpoint(int cycle) const {
    RunCheckpoint checkpoint;
    checkpoint.cycles_done = cycle;
    checkpoint.t_start = t_start();
    checkpoint.gamma_prev = carry_.gamma_prev;
    checkpoint.eps_v_prev = carry_.eps_v_prev;
    checkpoint.kinetic_start = carry_.kinetic_start;
    checkpoint.elastic_start = carry_.elastic_start;
    checkpoint.ledger_start = carry_.ledger_start;
    checkpoint.history = result_.history;
    checkpoint.cycles = result_.cycles;
    checkpoint.snapshots = result_.snapshots;
    checkpoint.wall_seconds = elapsed_seconds();
    checkpoint.preparation = result_.preparation;
    checkpoint.system = system_.state();
    return checkpoint;
  }

  void report_progress(int cycle, double gamma, double lambda) const {
    CycleProgress progress;
    progress.cycle = cycle;
    progress.cycles = scene_.loading.cycles;
    progress.gamma = gamma;
    progress.lambda = lambda;
    progress.elapsed_seconds = elapsed_seconds();
    options_.progress(progress);
  }

  RunResult finish() {
    result_.quasi_static = judge_quasi_static(result_.cycles);
    result_.wall_seconds = elapsed_seconds();
    return std::move(result_);
  }

  System& system_;
  const Scene& scene_;
  const RunOptions& options_;
  const RunCheckpoint* resume_;
  std::chrono::steady_clock::time_point wall_start_;  ///< a resumed run's starts earlier
  double dt_;
  std::int64_t steps_per_cycle_;
  std::int64_t steps_per_sample_;
  bool ledger_;
  CyclicLoad cyclic_;
  double area0_ = 0.0;  ///< the wall box's area at the start of loading
  CycleCarry carry_;
  int first_cycle_ = 1;
  std::optional<CycleDiagnostics> diagnostics_;
  RunResult result_;
};

}  // namespace

RunResult run_cyclic_test(System& system, const Scene& scene, const RunOptions& options) {
  return CyclicTest(system, scene, options).run();
}

void write_snapshots(io::H5Writer& out, const Scene& scene, const std::vector<Snapshot>& snapshots,
                     const std::string& root) {
  if (snapshots.empty()) return;
  const std::string L = scene.length_unit(), T = scene.time_unit();
  out.write_attributes(root, {{"description", std::string("state at the end of selected cycles")}});
  for (const Snapshot& s : snapshots) {
    char name[64];
    std::snprintf(name, sizeof name, "/cycle_%06d", s.cycle);
    const std::string group = root + name;
    const std::size_t n = s.x.size(), c = s.contact_i.size();
    out.write_attributes(group, {{"cycle", static_cast<std::int64_t>(s.cycle)}, {"t", s.time}});
    out.write_array(group, "x", s.x, n, 1, L, "disk centre x");
    out.write_array(group, "y", s.y, n, 1, L, "disk centre y");
    out.write_array(group, "radius", s.radius, n, 1, L, "disk radius");
    out.write_indices(group, "id", s.id,
                      "disk id (generation order) of each row; contact_i/contact_j are ids");
    out.write_array(group, "vx", s.vx, n, 1, L + "/" + T, "velocity x");
    out.write_array(group, "vy", s.vy, n, 1, L + "/" + T, "velocity y");
    out.write_array(group, "w", s.w, n, 1, "1/" + T, "angular velocity about +z");
    out.write_indices(group, "contact_i", s.contact_i, "disk id of the first disk");
    out.write_indices(group, "contact_j", s.contact_j, "disk id of the second disk");
    out.write_array(group, "contact_fx", s.contact_fx, c, 1, scene.stress_unit() + "*" + L,
                    "force on contact_i from contact_j, x (per unit thickness)");
    out.write_array(group, "contact_fy", s.contact_fy, c, 1, scene.stress_unit() + "*" + L,
                    "force on contact_i from contact_j, y (per unit thickness)");
    // A snapshot carried over from a checkpoint of an earlier build has no force parts: the
    // file then holds what that snapshot has (readers take the parts as optional).
    if (s.contact_fn.size() != c || s.contact_ft.size() != c || s.contact_sliding.size() != c)
      continue;
    out.write_array(group, "contact_fn", s.contact_fn, c, 1, scene.stress_unit() + "*" + L,
                    "normal force on contact_i, along the unit vector from contact_j to "
                    "contact_i (repulsion positive; per unit thickness)");
    out.write_array(group, "contact_ft", s.contact_ft, c, 1, scene.stress_unit() + "*" + L,
                    "tangential force on contact_i, along the normal turned +90 degrees (per "
                    "unit thickness)");
    out.write_indices(group, "contact_sliding", s.contact_sliding,
                      "1 if the contact slides (tangential spring at the Coulomb cap), else 0");
  }
}

std::vector<Snapshot> read_snapshots(const io::H5Reader& in, const std::string& root,
                                     const std::vector<int>& cycles) {
  std::vector<Snapshot> snapshots;
  for (int cycle : cycles) {
    char name[64];
    std::snprintf(name, sizeof name, "/cycle_%06d", cycle);
    const std::string group = root + name;
    Snapshot s;
    s.cycle = cycle;
    s.time = in.read_double_attribute(group, "t");
    s.x = in.read_array(group, "x");
    s.y = in.read_array(group, "y");
    s.radius = in.read_array(group, "radius");
    s.id = in.read_indices(group, "id");
    s.vx = in.read_array(group, "vx");
    s.vy = in.read_array(group, "vy");
    s.w = in.read_array(group, "w");
    s.contact_i = in.read_indices(group, "contact_i");
    s.contact_j = in.read_indices(group, "contact_j");
    s.contact_fx = in.read_array(group, "contact_fx");
    s.contact_fy = in.read_array(group, "contact_fy");
    // Files written before shakedown 0.2.0's ParaView output have no force components.
    if (in.has(group + "/contact_fn")) {
      s.contact_fn = in.read_array(group, "contact_fn");
      s.contact_ft = in.read_array(group, "contact_ft");
      s.contact_sliding = in.read_indices(group, "contact_sliding");
    }
    snapshots.push_back(std::move(s));
  }
  return snapshots;
}

void write_run(const std::string& path, const Scene& scene, const RunResult& result,
               io::PendingFiles* pending) {
  // The ParaView folder first: a run file under its final name (what --resume takes for a
  // finished run) then always has its folder beside it.
  if (scene.output.paraview && !result.snapshots.empty())
    write_paraview(paraview_folder(path), result.snapshots);
  io::H5Writer out(path);
  run_file::DemRunMeta m;
  m.program = std::string("shakedown ") + kVersion;
  m.units = scene.units == UnitSystem::si ? "SI" : "reduced";
  m.units_description =
      scene.units == UnitSystem::si
          ? "SI: m, kg, s, Pa; 2D forces per unit thickness (N/m), energies J/m"
          : "reduced: mean radius lambda = density rho = k_n = 1; time unit t_s = lambda "
            "sqrt(rho/k_n); energies per unit thickness";
  m.stress_unit = scene.stress_unit();
  m.length_unit = scene.length_unit();
  m.time_unit = scene.time_unit();
  m.energy_unit = scene.energy_unit();
  m.p0 = scene.loading.p0;
  m.amplitude = scene.loading.amplitude;
  m.period = scene.loading.period;
  m.cycles_requested = scene.loading.cycles;
  m.samples_per_cycle = scene.output.samples_per_cycle;
  m.complete = result.complete;
  m.collapsed = result.collapsed;
  m.status = result.status;
  m.cycles_done = result.cycles_done;
  m.wall_seconds = result.wall_seconds;
  m.time_step = result.time_step.dt;
  m.time_step_factor = result.time_step.factor;
  m.shortest_contact_period = result.time_step.shortest_period;
  m.steps_per_cycle = result.steps_per_cycle;
  m.preparation_source = result.preparation.source;
  m.sample_seed = result.preparation.source == "prepared"
                      ? static_cast<std::int64_t>(scene.grains.seed)
                      : std::int64_t{-1};
  m.initial_packing_fraction = result.preparation.packing_fraction;
  m.initial_coordination_number = result.preparation.coordination_number;
  m.preparation_drift_per_period = result.preparation.drift_per_period;
  m.quasi_static_judged = result.quasi_static.judged;
  m.quasi_static = result.quasi_static.quasi_static;
  m.quasi_static_summary = result.quasi_static.summary;
  m.quasi_static_median_phase_lag = result.quasi_static.median_phase_lag;
  m.quasi_static_median_inertial_number = result.quasi_static.median_inertial_number;
  m.quasi_static_median_kinetic_ratio = result.quasi_static.median_kinetic_ratio;
  m.quasi_static_max_phase_lag = QuasiStaticCriterion{}.max_phase_lag;
  m.quasi_static_max_inertial_number = QuasiStaticCriterion{}.max_inertial_number;
  run_file::write_dem_run_meta(out, m);
  out.write_text(run_file::kMeta, run_file::kSceneText, to_toml(scene),
                 "resolved scene (all defaults filled in)");
  out.write_table(run_file::kHistory, result.history);
  out.write_table(run_file::kCycles, result.cycles);
  write_snapshots(out, scene, result.snapshots, run_file::kSnapshots);
  out.commit(pending);
}

RunResult read_run(const std::string& path) {
  io::H5Reader in(path);
  const run_file::DemRunMeta m = run_file::read_dem_run_meta(in);
  RunResult r;
  r.history = in.read_table(run_file::kHistory);
  r.cycles = in.read_table(run_file::kCycles);
  r.complete = m.complete;
  r.collapsed = m.collapsed;
  r.status = m.status;
  r.cycles_done = static_cast<int>(m.cycles_done);
  r.wall_seconds = m.wall_seconds;
  r.time_step.dt = m.time_step;
  r.time_step.factor = m.time_step_factor;
  r.time_step.shortest_period = m.shortest_contact_period;
  r.steps_per_cycle = m.steps_per_cycle;
  r.preparation.source = m.preparation_source;
  r.preparation.packing_fraction = m.initial_packing_fraction;
  r.preparation.coordination_number = m.initial_coordination_number;
  r.preparation.drift_per_period = m.preparation_drift_per_period;
  require(static_cast<int>(r.cycles.rows()) == r.cycles_done,
          fmt::format("{}: /cycles has {} rows but /meta cycles_done = {}", path, r.cycles.rows(),
                      r.cycles_done));
  r.quasi_static = judge_quasi_static(r.cycles);
  return r;
}

std::vector<std::string> run_csv_paths(const std::string& h5_path) {
  std::filesystem::path stem(h5_path);
  stem.replace_extension();
  return {stem.string() + "_history.csv", stem.string() + "_cycles.csv"};
}

void write_run_csv(const std::string& h5_path, const RunResult& result, io::PendingFiles* pending) {
  const std::vector<std::string> paths = run_csv_paths(h5_path);
  io::write_csv(paths[0], result.history, pending);
  io::write_csv(paths[1], result.cycles, pending);
}

}  // namespace shakedown::dem
