#pragma once
/// @file
/// Error against run time of the integrators (`shakedown model accuracy`): γ_N and the
/// loop dissipation of the last cycle against the exact event-driven integrator, for
/// CVODE BDF and Adams over a range of tolerances, rate independent and viscoplastic
/// (several viscosities; their error includes the regularisation's own).

#include <string>
#include <vector>

#include "plasticity/integrate.hpp"

namespace shakedown::plasticity {

struct AccuracyOptions {
  std::vector<double> tolerances = {1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10};
  /// Viscoplastic cases: relaxation time of the innermost element η_v c_1 as a fraction of
  /// the period (η_v = fraction · period / c_1).
  std::vector<double> relaxation_fractions = {1e-2, 1e-3, 1e-4, 1e-6};
  double viscoplastic_tolerance = 1e-8;  ///< rtol of the viscoplastic convergence series
  double min_timing_seconds = 0.05;      ///< each case is repeated until it took this long
};

/// One integrator setting and what it achieved.
struct AccuracyCase {
  std::string integrator;         ///< "exact", "cvode-bdf", "cvode-adams"
  std::string formulation;        ///< "rate-independent" or "viscoplastic"
  double relative_tolerance = 0;  ///< CVODE rtol (0 for exact)
  double viscosity = 0;           ///< η_v (0 = rate independent)
  double relaxation_fraction = 0;
  double gamma_error = 0;        ///< |γ_N − γ_N,ref| / max(|γ_N,ref|, resilient strain)
  double dissipation_error = 0;  ///< |D_N − D_N,ref| / |D_N,ref| of the last cycle's loop
  double seconds = 0;            ///< mean wall time of one run
  long steps = 0, rhs_evaluations = 0;
  std::string status;  ///< "complete" or the run's message
};

struct AccuracyStudy {
  std::vector<AccuracyCase> cases;
  int cycles = 0;
  double reference_gamma = 0, reference_dissipation = 0, reference_seconds = 0;
  std::string recommendation;  ///< one sentence: the fastest setting within 1e-6 of exact
};

/// Runs the study on `model` (its viscosity is ignored; it must be one exact_supports)
/// along `path` (samples_per_cycle 0: cycles table only). Throws Error if the exact
/// integrator cannot be the reference for this model.
AccuracyStudy run_accuracy_study(const ModelParameters& model, const LoadPath& path,
                                 const AccuracyOptions& options = {});

/// Writes the study as CSV (one row per case) to `path`.
void write_accuracy_csv(const std::string& path, const AccuracyStudy& study);

}  // namespace shakedown::plasticity
