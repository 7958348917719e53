#include "dem/biaxial.hpp"

#include <chrono>
#include <cmath>
#include <filesystem>

#include <fmt/format.h>

#include "common/cycle_measures.hpp"
#include "common/cyclic_load.hpp"
#include "common/dem_run_file.hpp"
#include "common/error.hpp"
#include "common/hdf5_io.hpp"
#include "common/version.hpp"
#include "dem/paraview.hpp"
#include "dem/quasi_static.hpp"

namespace shakedown::dem {

namespace {

Table make_history_table(const Scene& s) {
  const std::string S = s.stress_unit(), L = s.length_unit(), T = s.time_unit(),
                    E = s.energy_unit();
  Table h("history", "time history of the cyclic biaxial test, sampled " +
                         std::to_string(s.output.samples_per_cycle) + " times per cycle");
  h.add_column("t", T, "time since the start of cyclic loading");
  h.add_column("sigma1", S, "applied stress on the walls normal to x (compression positive)");
  h.add_column("sigma2", S, "applied stress on the walls normal to y (compression positive)");
  h.add_column("sigma1_internal", S,
               "Love-Weber stress xx from all contacts (compression positive)");
  h.add_column("sigma2_internal", S,
               "Love-Weber stress yy from all contacts (compression positive)");
  h.add_column("sigma12_internal", S, "Love-Weber shear stress xy (symmetric part)");
  h.add_column("Lx", L, "wall box width");
  h.add_column("Ly", L, "wall box height");
  h.add_column("eps1", "1", "strain (Lx0 - Lx)/Lx0, compression positive");
  h.add_column("eps2", "1", "strain (Ly0 - Ly)/Ly0, compression positive");
  h.add_column("eps_v", "1", "volumetric strain eps1 + eps2, compaction positive");
  h.add_column("gamma", "1", "deviatoric strain eps2 - eps1");
  h.add_column("p", S, "mean applied stress (sigma1 + sigma2)/2");
  h.add_column("q", S, "applied deviatoric stress (sigma2 - sigma1)/2");
  h.add_column("kinetic_energy", E, "kinetic energy of disks and walls");
  h.add_column("contacts", "1", "disk-disk contacts");
  h.add_column("sliding_contacts", "1", "disk-disk contacts at the Coulomb limit");
  if (s.output.energy_ledger) {
    h.add_column("elastic_energy", E,
                 "energy stored in contact springs (normal, tangential, walls)");
    h.add_column("wall_work", E, "cumulative work of the applied stresses on the walls");
    h.add_column("frictional_dissipation", E, "cumulative Coulomb sliding dissipation");
    h.add_column("viscous_dissipation", E, "cumulative viscous (damping) dissipation");
  }
  return h;
}

Table make_cycle_table(const Scene& s) {
  const std::string S = s.stress_unit(), E = s.energy_unit();
  Table c("cycles", "per-cycle measures of the cyclic biaxial test (cycle N: (N-1) t0 .. N t0)");
  add_cycle_columns(c, S, s.time_unit());
  c.add_column("sliding_fraction_max", "1", "n_s: max over the cycle of sliding/contacts");
  c.add_column("contacts", "1", "disk-disk contacts at the end of the cycle");
  c.add_column("contacts_made", "1", "contacts created during the cycle");
  c.add_column("contacts_broken", "1", "contacts opened during the cycle");
  c.add_column("packing_fraction", "1", "disk area / wall box area at the end");
  c.add_column("coordination_number", "1", "(2 disk-disk + disk-wall contacts) / disks");
  CycleDiagnostics::add_columns(c);
  if (s.output.energy_ledger) {
    c.add_column("wall_work", E, "work of the applied stresses during the cycle");
    c.add_column("kinetic_energy_change", E, "change of kinetic energy over the cycle");
    c.add_column("elastic_energy_change", E, "change of stored elastic energy over the cycle");
    c.add_column("frictional_dissipation", E, "Coulomb sliding dissipation during the cycle");
    c.add_column("viscous_dissipation", E, "viscous dissipation during the cycle");
    c.add_column("ledger_residual", E,
                 "wall_work - kinetic_change - elastic_change - frictional - viscous");
    c.add_column("micro_dissipation", S, "(frictional + viscous) / (Lx0 Ly0)");
  }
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

}  // namespace

RunResult run_cyclic_test(System& system, const Scene& scene, const RunOptions& options) {
  const RunCheckpoint* resume = options.resume;
  // A resumed run's clock starts at the time already spent.
  const auto wall_start = std::chrono::steady_clock::now() -
                          std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                              std::chrono::duration<double>(resume ? resume->wall_seconds : 0.0));
  RunResult result;
  result.history = make_history_table(scene);
  result.cycles = make_cycle_table(scene);
  const auto& load = scene.loading;
  const double p0 = load.p0, amp = load.amplitude, t0 = load.period;
  const double dt = system.dt();
  result.time_step.dt = dt;
  result.time_step.shortest_period = shortest_contact_period(
      scene, *std::min_element(system.particles().radius.begin(), system.particles().radius.end()),
      system.right_wall().mass);
  result.time_step.factor = dt / result.time_step.shortest_period;
  const auto steps_per_cycle = static_cast<std::int64_t>(std::llround(t0 / dt));
  result.steps_per_cycle = steps_per_cycle;
  const std::int64_t steps_per_sample =
      std::max<std::int64_t>(1, steps_per_cycle / scene.output.samples_per_cycle);
  const bool ledger = scene.output.energy_ledger;

  const CyclicLoad cyclic{p0, amp, t0, resume ? resume->t_start : system.time()};
  const double t_start = cyclic.t_start;
  system.sigma1_of_t = [cyclic](double t) { return cyclic.sigma1(t); };
  system.sigma2_of_t = [cyclic](double t) { return cyclic.sigma2(t); };
  system.field_of_t = nullptr;

  const double area0 = system.width0() * system.height0();
  double gamma_prev_cycle = 0.0, epsv_prev_cycle = 0.0;
  double kinetic_start = system.kinetic_energy();
  double elastic_start = ledger ? system.elastic_energy() : 0.0;
  EnergyLedger ledger_start = system.ledger();
  int first_cycle = 1;
  result.preparation = options.preparation;
  if (resume) {
    require(resume->cycles_done >= 0 && resume->cycles_done <= load.cycles &&
                resume->history.columns().size() == result.history.columns().size() &&
                resume->cycles.columns().size() == result.cycles.columns().size() &&
                static_cast<int>(resume->cycles.rows()) == resume->cycles_done,
            "a checkpoint does not fit the scene's run (cycles or table columns differ)");
    gamma_prev_cycle = resume->gamma_prev;
    epsv_prev_cycle = resume->eps_v_prev;
    kinetic_start = resume->kinetic_start;
    elastic_start = resume->elastic_start;
    ledger_start = resume->ledger_start;
    result.history = resume->history;
    result.cycles = resume->cycles;
    result.snapshots = resume->snapshots;
    result.cycles_done = resume->cycles_done;
    result.preparation = resume->preparation;
    first_cycle = resume->cycles_done + 1;
  }

  double mean_radius = 0.0;
  for (double r : system.particles().radius) mean_radius += r;
  mean_radius /= static_cast<double>(system.particles().size());
  CycleDiagnostics diagnostics(steps_per_cycle, 2.0 * mean_radius, scene.grains.density);

  auto sample = [&](double t_rel) {
    const double e1 = system.strain1(), e2 = system.strain2();
    const double q = cyclic.q(system.time());
    const auto s = system.internal_stress();
    const double kinetic = system.kinetic_energy(), elastic = system.elastic_energy();
    diagnostics.add_sample(system.time(), e2 - e1, p0 + q, kinetic, elastic);
    std::vector<double> row = {t_rel,
                               p0,
                               p0 + 2.0 * q,
                               s[0],
                               s[1],
                               s[2],
                               system.width(),
                               system.height(),
                               e1,
                               e2,
                               e1 + e2,
                               e2 - e1,
                               p0 + q,
                               q,
                               kinetic,
                               static_cast<double>(system.counters().contacts),
                               static_cast<double>(system.counters().sliding)};
    if (ledger) {
      row.push_back(elastic);
      row.push_back(system.ledger().wall_work);
      row.push_back(system.ledger().frictional_dissipation);
      row.push_back(system.ledger().viscous_dissipation);
    }
    result.history.append_row(row);
  };

  if (!resume) sample(0.0);
  result.status = "complete";
  try {
    for (int cycle = first_cycle; cycle <= load.cycles; ++cycle) {
      system.reset_counters();
      double w_dev = 0.0, w_total = 0.0, w_load = 0.0;
      double gamma_old = system.strain2() - system.strain1();
      double epsv_old = system.strain1() + system.strain2();
      double q_old = cyclic.q(system.time());
      double gamma_max = gamma_old;
      diagnostics.start_cycle(system.time(), gamma_old);
      std::int64_t step = 0;
      bool interrupted = false, collapsing = false;
      system.advance(steps_per_cycle, [&]() {
        ++step;
        const double gamma = system.strain2() - system.strain1();
        const double epsv = system.strain1() + system.strain2();
        const double q = cyclic.q(system.time());
        const double dw = 0.5 * (q + q_old) * (gamma - gamma_old);
        w_dev += dw;
        w_total += dw + (p0 + 0.5 * (q + q_old)) * (epsv - epsv_old);
        if (2 * step <= steps_per_cycle) w_load += dw;
        gamma_max = std::max(gamma_max, gamma);
        diagnostics.add_step(gamma);
        gamma_old = gamma;
        epsv_old = epsv;
        q_old = q;
        // The cap is checked at every step, not at the end of the cycle: a flowing sample
        // covers many times the cap within one cycle (γ = 2.64 with a cap of 0.2).
        if (std::abs(gamma) > load.collapse_strain || std::abs(epsv) > load.collapse_strain) {
          collapsing = true;
          return false;
        }
        if (step % steps_per_sample != 0) return true;
        sample(static_cast<double>(cycle - 1) * t0 + static_cast<double>(step) * dt);
        interrupted = options.interrupt && options.interrupt->load(std::memory_order_relaxed);
        return !interrupted;
      });
      if (interrupted) {
        result.status = "interrupted at cycle " + std::to_string(cycle);
        result.complete = false;
        result.quasi_static = judge_quasi_static(result.cycles);
        result.wall_seconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
        return result;
      }
      const double gamma = gamma_old, epsv = epsv_old;
      if (collapsing) {
        // The history ends where the cap was passed; the cycle is not closed, so it has
        // no row in /cycles (cycles_done counts the closed ones).
        sample(static_cast<double>(cycle - 1) * t0 + static_cast<double>(step) * dt);
        result.collapsed = true;
        result.status = fmt::format(
            "incremental collapse during cycle {} (t = {:.6g} {} into it): |gamma| = {:.4g}, "
            "|eps_v| = {:.4g} beyond loading.collapse_strain = {:g}",
            cycle, static_cast<double>(step) * dt, scene.time_unit(), std::abs(gamma),
            std::abs(epsv), load.collapse_strain);
        break;
      }
      CycleMeasures measures;
      measures.cycle = cycle;
      measures.t_end = system.time() - t_start;
      measures.gamma = gamma;
      measures.eps_v = epsv;
      measures.gamma_max = gamma_max;
      measures.q_range = 0.5 * p0 * amp;
      measures.loop_dissipation = w_dev;
      measures.loop_dissipation_total = w_total;
      measures.loading_work = w_load;
      std::vector<double> row = cycle_row(measures, gamma_prev_cycle, epsv_prev_cycle);
      row.insert(row.end(), {system.counters().max_sliding_fraction,
                             static_cast<double>(system.counters().contacts),
                             static_cast<double>(system.counters().made),
                             static_cast<double>(system.counters().broken),
                             system.packing_fraction(), system.coordination_number()});
      const std::vector<double> diagnosed = diagnostics.finish();
      row.insert(row.end(), diagnosed.begin(), diagnosed.end());
      if (ledger) {
        const double kinetic = system.kinetic_energy(), elastic = system.elastic_energy();
        const EnergyLedger& now = system.ledger();
        const double work = now.wall_work - ledger_start.wall_work;
        const double fric = now.frictional_dissipation - ledger_start.frictional_dissipation;
        const double visc = now.viscous_dissipation - ledger_start.viscous_dissipation;
        const double dk = kinetic - kinetic_start, de = elastic - elastic_start;
        row.insert(row.end(),
                   {work, dk, de, fric, visc, work - dk - de - fric - visc, (fric + visc) / area0});
        kinetic_start = kinetic;
        elastic_start = elastic;
        ledger_start = now;
      }
      result.cycles.append_row(row);
      result.cycles_done = cycle;
      gamma_prev_cycle = gamma;
      epsv_prev_cycle = epsv;
      if (scene.output.snapshot_every_cycles > 0 && cycle % scene.output.snapshot_every_cycles == 0)
        result.snapshots.push_back(take_snapshot(system, cycle, system.time() - t_start));
      if (options.checkpoint && options.checkpoint_every > 0 &&
          cycle % options.checkpoint_every == 0 && cycle < load.cycles) {
        RunCheckpoint checkpoint;
        checkpoint.cycles_done = cycle;
        checkpoint.t_start = t_start;
        checkpoint.gamma_prev = gamma_prev_cycle;
        checkpoint.eps_v_prev = epsv_prev_cycle;
        checkpoint.kinetic_start = kinetic_start;
        checkpoint.elastic_start = elastic_start;
        checkpoint.ledger_start = ledger_start;
        checkpoint.history = result.history;
        checkpoint.cycles = result.cycles;
        checkpoint.snapshots = result.snapshots;
        checkpoint.wall_seconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
        checkpoint.preparation = result.preparation;
        checkpoint.system = system.state();
        options.checkpoint(checkpoint);
      }
      if (options.progress) {
        CycleProgress pr;
        pr.cycle = cycle;
        pr.cycles = load.cycles;
        pr.gamma = gamma;
        pr.lambda = row[11];
        pr.elapsed_seconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
        options.progress(pr);
      }
    }
    result.complete = !result.collapsed;
  } catch (const NumericalFailure& failure) {
    result.complete = false;
    result.status = std::string("numerical failure: ") + failure.what();
  }
  result.quasi_static = judge_quasi_static(result.cycles);
  result.wall_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  return result;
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
