#pragma once
/// @file
/// Shakedown checks of the nested-surface model (docs/physics.md §1, §3), three ways:
///
///  1. static (Melan): does one fixed backstress α keep a whole stress cycle inside the
///     innermost surface, |x(t) − α| ≤ R_1, with α reachable inside the outer structure?
///     The smallest interval holding the sampled driving variable x = q or q/p (the model
///     is one-dimensional in x, so the enclosing ball of the samples is that interval).
///  2. incremental: run cycles and classify the response from its per-cycle series
///     (classify_response, run_until_classified) into the four categories of docs/physics.md §1
///     (Collins & Boulbibane), incremental collapse kept apart from ratcheting.
///  3. limits: the DEM amplitudes Δσ (docs/physics.md §2.4) where the regime changes, by bisection
///     in log Δσ over the incremental check (find_limits), with the Melan limits beside them.
///
/// Energies are per unit volume [stress]; strains [1]; "per cycle" means per load cycle N.

#include "plasticity/classify.hpp"  // 2. incremental check
#include "plasticity/limits.hpp"    // 3. limits
#include "plasticity/melan.hpp"     // 1. static (Melan) check
