/// @file
/// One DEM time step, in stages (docs/dem.md, "The time step"):
///   1. predict the disks and the walls to t + dt (and check the neighbour list);
///   2. pair forces, added straight into the two disks' force sums;
///   3. per disk, once its sum is complete (dem/detail/disk_update.hpp): wall contacts, field,
///      correction (and, in a fused velocity Verlet step, the disk's prediction for the next
///      step, which then needs only the walls predicted in stage 1); in the AVX2 and AVX-512
///      passes, velocity Verlet corrects four disks at a time (correct_disks);
///   4. the walls: applied load, the disks' reactions, correction;
///   5. the energy ledger and the counters.
///
/// Order of the sums, and why the trajectory does not depend on the thread count. A disk's
/// force is the sum of its pairs' forces, added in pair order (rows of the half list by
/// `first`, each row by `second`): the pairs in which it is `second` (all in rows before its
/// own), then its own row. Once row i is done, no later row contains disk i (a row holds
/// only larger indices), so disk i is corrected in the same pass: right there, or in the
/// AVX2 and AVX-512 passes once its aligned group of four disks is complete (correct_disks).
/// With T threads, the disks are cut into T contiguous blocks of equal pair counts, each
/// beginning at a multiple of four disks. A pair whose `second` lies in a later block than
/// its `first` (a cross pair; few, along the blocks' borders) is computed first, into a
/// buffer, and added by both blocks at the place pair order gives it: by the later block
/// before its own rows (all its pairs come later in pair order), by the earlier one at its
/// place in the row. Every disk therefore sums the same numbers in the same order for any T,
/// and one thread is the case with no cross pairs.

#include "dem/detail/system_step.hpp"

#include <omp.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <string>
#include <type_traits>
#include <vector>

#include "common/error.hpp"
#include "dem/detail/contact_model.hpp"
#include "dem/detail/disk_update.hpp"
#include "dem/detail/pair_kernel.hpp"
#include "dem/kernel/system.hpp"

namespace shakedown::dem {

// ---- 1. Prediction -------------------------------------------------------------------------

/// Predicts disks [begin, end) to t + dt (Gear: in place; velocity Verlet: into the step's
/// disks, step_disks(fused)) and returns the largest squared displacement since the list
/// was built. A fused step (step_impl) predicts the next step in its corrector pass
/// (correct_disk), and this pass runs only when that prediction is missing.
template <IntegratorKind I>
double System::predict_disks(std::int64_t begin, std::int64_t end, bool fused) {
  Particles& p = p_;
  const double dt = dt_;
  const detail::GearPredictor predict(dt);
  double* const to_x = fused ? next_x_.data() : p.x.data();
  double* const to_y = fused ? next_y_.data() : p.y.data();
  double* const to_vx = fused ? next_vx_.data() : p.vx.data();
  double* const to_vy = fused ? next_vy_.data() : p.vy.data();
  double* const to_w = fused ? next_w_.data() : p.w.data();
  double max_disp2 = 0.0;
  for (std::int64_t i = begin; i < end; ++i) {
    double x = 0.0, y = 0.0;
    if constexpr (I == IntegratorKind::gear5) {
      predict.apply(p.x[i], p.vx[i], p.ax[i], p.bx[i], p.cx[i], p.ex[i]);
      predict.apply(p.y[i], p.vy[i], p.ay[i], p.by[i], p.cy[i], p.ey[i]);
      predict.apply_rate(p.w[i], p.aw[i], p.bw[i], p.cw[i], p.ew[i]);
      x = p.x[i];
      y = p.y[i];
    } else {
      // All read before any is stored (the targets may be the state's own arrays).
      const detail::VerletPredictor verlet{dt};
      x = verlet.position(p.x[i], p.vx[i], p.ax[i]);
      y = verlet.position(p.y[i], p.vy[i], p.ay[i]);
      const double vx = verlet.velocity(p.vx[i], p.ax[i]), vy = verlet.velocity(p.vy[i], p.ay[i]);
      const double w = verlet.velocity(p.w[i], p.aw[i]);
      to_x[i] = x;
      to_y[i] = y;
      to_vx[i] = vx;
      to_vy[i] = vy;
      to_w[i] = w;
    }
    const double ux = x - x_at_build_[i], uy = y - y_at_build_[i];
    max_disp2 = std::max(max_disp2, ux * ux + uy * uy);
  }
  return max_disp2;
}

detail::DiskView System::step_disks(bool fused) {
  if (fused)
    return detail::DiskView(p_, next_x_, next_y_, next_vx_, next_vy_, next_w_, x_at_build_,
                            y_at_build_);
  return detail::DiskView(p_, p_.x, p_.y, p_.vx, p_.vy, p_.w, x_at_build_, y_at_build_);
}

template <IntegratorKind I>
void System::predict_walls() {
  const detail::GearPredictor predict(dt_);
  for (MovingWall* wall : {&right_, &top_}) {
    if constexpr (I == IntegratorKind::gear5) {
      predict.apply(wall->displacement, wall->v, wall->a, wall->b, wall->c, wall->e);
    } else {
      const detail::VerletPredictor verlet{dt_};
      wall->displacement = verlet.position(wall->displacement, wall->v, wall->a);
      wall->v = verlet.velocity(wall->v, wall->a);
    }
  }
}

// ---- 2. Pair forces ------------------------------------------------------------------------

namespace {

// The kernels are the one body, pair_run, compiled for three instruction sets (and so is the
// block's pass around it, block_pass): the baseline, AVX2 with FMA, and AVX-512 (F, VL, DQ,
// BW) besides. They give the same bits: this file is compiled with -ffp-contract=off
// (dem/CMakeLists.txt), so the only fused multiply–adds are the explicit simd::fma of the
// lens polynomial, which round once with or without the instruction, and AVX-512 changes
// how lanes are selected, masked and stored, not what is computed in them. Every function they call
// with a simd::Vd (simd.hpp, the generic contact model and lens polynomial, disk_update.hpp's
// predictor and correction) is always inlined, so none is called out of line: GCC passes a 32-byte
// vector in a register from AVX code and in memory from SSE2 code, so such a call between the two
// would be wrong (at -O0 and -O1 GCC does not inline plain `inline` templates). The test
// dem_no_vector_calls (tests/CMakeLists.txt) checks that the DEM library defines no
// function with a vector in its signature.
#if defined(__x86_64__)
template <IntegratorKind I, NormalLaw L, bool Friction, bool Ledger, bool Contiguous>
[[gnu::target("avx2,fma")]] void pair_run_avx2(const detail::StepContext& c,
                                               const detail::DiskView& p, const detail::PairView& q,
                                               const detail::PairRun& run,
                                               const detail::PairOut& out,
                                               detail::StepTally& tally) {
  detail::pair_run<I, L, Friction, Ledger, Contiguous>(c, p, q, run, out, tally);
}
template <IntegratorKind I, NormalLaw L, bool Friction, bool Ledger, bool Contiguous>
[[gnu::target("avx2,fma,avx512f,avx512vl,avx512dq,avx512bw")]] void pair_run_avx512(
    const detail::StepContext& c, const detail::DiskView& p, const detail::PairView& q,
    const detail::PairRun& run, const detail::PairOut& out, detail::StepTally& tally) {
  detail::pair_run<I, L, Friction, Ledger, Contiguous, true>(c, p, q, run, out, tally);
}
#endif

template <IntegratorKind I, NormalLaw L, bool Friction, bool Ledger, bool Contiguous>
void pair_run_baseline(const detail::StepContext& c, const detail::DiskView& p,
                       const detail::PairView& q, const detail::PairRun& run,
                       const detail::PairOut& out, detail::StepTally& tally) {
  detail::pair_run<I, L, Friction, Ledger, Contiguous>(c, p, q, run, out, tally);
}

/// The kernel in use (pair_kernel): −1 until first asked (then the widest), else a
/// PairKernel's value (use_pair_kernel). Read once per block's pass and per run of cross
/// pairs.
std::atomic<int> kernel_choice{-1};

/// Forces of the pairs of `run` into `out`, by the kernel in use (by default the widest this
/// processor runs; use_pair_kernel).
template <IntegratorKind I, NormalLaw L, bool Friction, bool Ledger, bool Contiguous>
void pair_forces(const detail::StepContext& c, const detail::DiskView& p, const detail::PairView& q,
                 const detail::PairRun& run, const detail::PairOut& out, detail::StepTally& tally) {
#if defined(__x86_64__)
  switch (pair_kernel()) {
    case PairKernel::avx512:
      return pair_run_avx512<I, L, Friction, Ledger, Contiguous>(c, p, q, run, out, tally);
    case PairKernel::avx2:
      return pair_run_avx2<I, L, Friction, Ledger, Contiguous>(c, p, q, run, out, tally);
    case PairKernel::baseline:
      break;
  }
#endif
  pair_run_baseline<I, L, Friction, Ledger, Contiguous>(c, p, q, run, out, tally);
}

}  // namespace

bool pair_kernel_available(PairKernel kernel) {
  switch (kernel) {
    case PairKernel::avx512:
      return detail::processor_has_avx512();
    case PairKernel::avx2:
      return detail::processor_has_avx2_fma();
    case PairKernel::baseline:
      break;
  }
  return true;
}

void use_pair_kernel(PairKernel kernel) {
  require(pair_kernel_available(kernel), std::string("the ") + pair_kernel_name(kernel) +
                                             " pair kernel does not run on this processor");
  kernel_choice.store(static_cast<int>(kernel));
}

PairKernel pair_kernel() {
  int choice = kernel_choice.load(std::memory_order_relaxed);
  if (choice < 0) {
    choice = static_cast<int>(detail::processor_has_avx512()     ? PairKernel::avx512
                              : detail::processor_has_avx2_fma() ? PairKernel::avx2
                                                                 : PairKernel::baseline);
    kernel_choice.store(choice, std::memory_order_relaxed);
  }
  return static_cast<PairKernel>(choice);
}

const char* pair_kernel_name(PairKernel kernel) {
  switch (kernel) {
    case PairKernel::avx512:
      return "AVX-512 (F, VL, DQ, BW; four lanes)";
    case PairKernel::avx2:
      return "AVX2 (with FMA)";
    case PairKernel::baseline:
      break;
  }
  return "baseline (the build's instruction set)";
}

template <IntegratorKind I, NormalLaw L, bool Friction, bool Ledger>
void System::cross_forces(const detail::StepContext& c, const Block& block,
                          detail::StepTally& tally) {
  const detail::PairRun run{0, cross_pairs_.data() + block.cross_begin,
                            block.cross_end - block.cross_begin};
  detail::StepTally counts;
  pair_forces<I, L, Friction, Ledger, false>(
      c, step_disks(c.predict_next), detail::PairView(pairs_), run,
      detail::PairOut(cross_force_, block.cross_begin), counts);
  tally.add(counts);
  if constexpr (Ledger) {
    // The losses in pair order, so that the tallies do not depend on the kernel or on how
    // the pairs fell into lanes.
    for (std::int64_t x = block.cross_begin; x < block.cross_end; ++x) {
      tally.fric_loss += cross_force_.fric[x];
      tally.visc_loss -= cross_force_.visc[x];
    }
  }
}

// ---- 2 + 3 for one block ---------------------------------------------------------------

namespace {

/// What one block's pass (stages 2 and 3) works on besides the disks and the pairs: its
/// disks begin…end, the rows, the cross pairs into it (cross_in, indices into cross_pairs)
/// and from it (cross_begin on, in pair order), their forces, the disks' force sums, the
/// batch buffer and where the wall reactions go.
struct BlockPass {
  std::int64_t begin = 0, end = 0;
  const std::int64_t *row_start = nullptr, *row_cross = nullptr;
  const std::int64_t* cross_pairs = nullptr;
  const std::int64_t* cross_in = nullptr;
  std::int64_t cross_in_count = 0, cross_begin = 0;
  const double *cross_fx = nullptr, *cross_fy = nullptr, *cross_torque = nullptr;
  detail::ForceSum* sums = nullptr;
  detail::PairOut batch;
  std::vector<std::array<double, 2>>* reactions = nullptr;
};

/// Whether the build's own instruction set has AVX2 (-march=native on such a machine): then
/// its pass corrects four disks at a time as the AVX2 and AVX-512 passes do (in SSE2 alone, GCC
/// builds the four-lane vectors through memory, which costs more than the scalar code).
#if defined(__AVX2__)
constexpr bool kBaselineIsWide = true;
#else
constexpr bool kBaselineIsWide = false;
#endif

/// The pass of one block, compiled for each instruction set like the pair kernel (K: its
/// kernel, and for AVX2 and AVX-512 the correction four disks at a time). All give the same
/// bits (correct_four performs correct_disk's operations lane by lane).
template <IntegratorKind I, NormalLaw L, bool Friction, bool Field, bool Ledger, PairKernel K>
[[gnu::always_inline]] inline void block_pass(const detail::StepContext& c,
                                              const detail::DiskView& p, const detail::PairView& q,
                                              const BlockPass& b, detail::StepTally& tally_out) {
  constexpr bool kWide = K != PairKernel::baseline || kBaselineIsWide;
  // A local tally: the counters stay in registers (the pairs' byte stores could alias
  // the caller's).
  detail::StepTally tally = tally_out;
  const std::int64_t *row_start = b.row_start, *row_cross = b.row_cross;
  const double *cross_fx = b.cross_fx, *cross_fy = b.cross_fy, *cross_torque = b.cross_torque;
  detail::ForceSum* sums = b.sums;
  // Pairs of earlier blocks into this one come first in pair order.
  for (std::int64_t n = 0; n < b.cross_in_count; ++n) {
    const std::int64_t x = b.cross_in[n];
    detail::ForceSum& s = sums[q.second[b.cross_pairs[x]]];
    s.fx -= cross_fx[x];
    s.fy -= cross_fy[x];
    s.torque += cross_torque[x];
  }
  b.reactions->clear();
  double max_disp2 = 0.0;
  std::int64_t x = b.cross_begin;
  std::int64_t corrected = b.begin;  // the first disk not yet corrected
  // Pair forces are computed a batch of whole rows at a time (up to kPairBatch pairs, or
  // one longer row) into a small buffer, by the pair kernel, then added and the rows'
  // disks corrected, in pair order. A batch ends at a row with cross pairs (computed
  // before, by cross_forces).
  const detail::PairOut& batch = b.batch;  // partition_blocks sizes it to the longest row
  // The losses of the pairs, one sum each in pair order over the whole block: its bits do
  // not depend on where the batches end, nor on which pairs the list holds besides the
  // contacts (a pair that does not touch adds an exact zero), so not on the skin either.
  double fric_loss = tally.fric_loss, visc_loss = tally.visc_loss;
  for (std::int64_t i = b.begin; i < b.end;) {
    const std::int64_t k0 = row_start[i];
    std::int64_t i_end = i + 1;
    while (i_end < b.end && row_cross[i_end - 1] == row_start[i_end] &&
           row_cross[i_end] - k0 <= detail::kPairBatch)
      ++i_end;
    const std::int64_t k1 = row_cross[i_end - 1];
    const detail::PairRun run{k0, nullptr, k1 - k0};
#if defined(__x86_64__)
    if constexpr (K == PairKernel::avx512)
      pair_run_avx512<I, L, Friction, Ledger, true>(c, p, q, run, batch, tally);
    else if constexpr (K == PairKernel::avx2)
      pair_run_avx2<I, L, Friction, Ledger, true>(c, p, q, run, batch, tally);
    else
#endif
      pair_run_baseline<I, L, Friction, Ledger, true>(c, p, q, run, batch, tally);
    // Added in pair order, in flat loops (rows are ~2.5 pairs long: a loop per row would
    // mispredict its exit once per disk). With the ledger, the losses too, in pair order (so
    // that the tallies do not depend on the kernel or on how the pairs fell into lanes): in
    // the loop of the forces, their chains of additions wait for each other's results while
    // the forces are added, not after them.
    for (std::int64_t k = k0; k < k1; ++k) {
      if constexpr (Ledger) {
        fric_loss += batch.fric[k - k0];
        visc_loss -= batch.visc[k - k0];
      }
      const double fx = batch.fx[k - k0], fy = batch.fy[k - k0], torque = batch.torque[k - k0];
      detail::ForceSum& own = sums[q.first[k]];
      own.fx += fx;
      own.fy += fy;
      own.torque += torque;
      detail::ForceSum& other = sums[q.second[k]];
      other.fx -= fx;
      other.fy -= fy;
      other.torque += torque;
    }
    // Only the batch's last row can have cross pairs; they come last in its row.
    detail::ForceSum& last = sums[i_end - 1];
    for (std::int64_t k = row_cross[i_end - 1]; k < row_start[i_end]; ++k, ++x) {
      last.fx += cross_fx[x];
      last.fy += cross_fy[x];
      last.torque += cross_torque[x];
    }
    i = i_end;
    corrected = detail::correct_disks<I, Field, Ledger, kWide>(c, p, corrected, i, i == b.end, sums,
                                                               *b.reactions, tally, max_disp2);
  }
  tally.fric_loss = fric_loss;
  tally.visc_loss = visc_loss;
  tally.max_disp2 = max_disp2;
  tally_out = tally;
}

#if defined(__x86_64__)
template <IntegratorKind I, NormalLaw L, bool Friction, bool Field, bool Ledger>
[[gnu::target("avx2,fma")]] void block_pass_avx2(const detail::StepContext& c,
                                                 const detail::DiskView& p,
                                                 const detail::PairView& q, const BlockPass& b,
                                                 detail::StepTally& tally) {
  block_pass<I, L, Friction, Field, Ledger, PairKernel::avx2>(c, p, q, b, tally);
}
template <IntegratorKind I, NormalLaw L, bool Friction, bool Field, bool Ledger>
[[gnu::target("avx2,fma,avx512f,avx512vl,avx512dq,avx512bw")]] void block_pass_avx512(
    const detail::StepContext& c, const detail::DiskView& p, const detail::PairView& q,
    const BlockPass& b, detail::StepTally& tally) {
  block_pass<I, L, Friction, Field, Ledger, PairKernel::avx512>(c, p, q, b, tally);
}
#endif

template <IntegratorKind I, NormalLaw L, bool Friction, bool Field, bool Ledger>
void block_pass_baseline(const detail::StepContext& c, const detail::DiskView& p,
                         const detail::PairView& q, const BlockPass& b, detail::StepTally& tally) {
  block_pass<I, L, Friction, Field, Ledger, PairKernel::baseline>(c, p, q, b, tally);
}

}  // namespace

template <IntegratorKind I, NormalLaw L, bool Friction, bool Field, bool Ledger>
void System::forces_and_correct(const detail::StepContext& c, Block& block,
                                detail::StepTally& tally) {
  BlockPass b;
  b.begin = block.begin;
  b.end = block.end;
  b.row_start = pairs_.row_start.data();
  b.row_cross = row_cross_.data();
  b.cross_pairs = cross_pairs_.data();
  b.cross_in = block.cross_in.data();
  b.cross_in_count = static_cast<std::int64_t>(block.cross_in.size());
  b.cross_begin = block.cross_begin;
  b.cross_fx = cross_force_.fx.data();
  b.cross_fy = cross_force_.fy.data();
  b.cross_torque = cross_force_.torque.data();
  b.sums = sums_.data();
  b.batch = detail::PairOut(block.batch, 0);
  b.reactions = &block.wall_reactions;
  const detail::DiskView p = step_disks(c.predict_next);
  const detail::PairView q(pairs_);
#if defined(__x86_64__)
  switch (pair_kernel()) {
    case PairKernel::avx512:
      return block_pass_avx512<I, L, Friction, Field, Ledger>(c, p, q, b, tally);
    case PairKernel::avx2:
      return block_pass_avx2<I, L, Friction, Field, Ledger>(c, p, q, b, tally);
    case PairKernel::baseline:
      break;
  }
#endif
  block_pass_baseline<I, L, Friction, Field, Ledger>(c, p, q, b, tally);
}

// ---- 4. Walls ------------------------------------------------------------------------------

template <IntegratorKind I, bool Ledger>
void System::correct_walls(const detail::StepContext& c, detail::StepTally& tally) {
  // The reactions are summed in disk order (blocks in order, disks in order in each), so
  // the walls' motion does not depend on the thread count.
  double force_on_right = 0.0, force_on_top = 0.0;
  for (const Block& block : blocks_) {
    for (const auto& [right, top] : block.wall_reactions) {
      force_on_right += right;
      force_on_top += top;
    }
  }
  right_.contact_force = force_on_right;
  top_.contact_force = force_on_top;
  const double nu_wall = scene_.walls.damping_rate;
  const double load_right = -sigma1_ * height(), load_top = -sigma2_ * width();
  const detail::GearCorrector gear(c.dt);
  for (auto [wall, load] : {std::pair{&right_, load_right}, std::pair{&top_, load_top}}) {
    const double a_new = (wall->contact_force + load) / wall->mass - nu_wall * wall->v;
    if constexpr (Ledger) tally.wall_visc += wall->mass * nu_wall * wall->v * wall->v * c.dt;
    if constexpr (I == IntegratorKind::gear5) {
      gear.apply(wall->displacement, wall->v, wall->a, wall->b, wall->c, wall->e, a_new);
    } else {
      wall->v += 0.5 * c.dt * (a_new - wall->a);
      wall->a = a_new;
    }
  }
}

// ---- The step ------------------------------------------------------------------------------

template <IntegratorKind I, NormalLaw L, bool Friction, bool Field, bool Ledger>
void System::step_impl() {
  static_assert(!(Field && Ledger), "the ledger is off under a field (System::advance)");
  const auto n = static_cast<std::int64_t>(p_.size());
  const int threads = static_cast<int>(blocks_.size());
  // Time from a step count, not by repeated addition (no drift of the load phase).
  const double t_new = time_origin_ + static_cast<double>(steps_ + 1) * dt_;

  // 1. Predict disks and walls to t + dt (velocity Verlet: done by the last step's
  // corrector pass unless the disks have changed since).
  double max_disp2 = 0.0;
  // A step right after a dropped prediction does not predict the next one: its caller may
  // change the disks after every step (the settling of sample.cpp damps them).
  const bool fused = I == IntegratorKind::velocity_verlet && fuse_prediction_ && !dropped_;
  dropped_ = false;
  if (fused && predicted_) {
    max_disp2 = next_max_disp2_;
  } else if (threads == 1) {
    max_disp2 = predict_disks<I>(0, n, fused);
  } else {
#pragma omp parallel for num_threads(threads) schedule(static) reduction(max : max_disp2)
    for (int b = 0; b < threads; ++b)
      max_disp2 = std::max(max_disp2, predict_disks<I>(blocks_[b].begin, blocks_[b].end, fused));
  }
  const std::vector<double>& x_step = fused ? next_x_ : p_.x;
  const std::vector<double>& y_step = fused ? next_y_ : p_.y;
  detail::StepContext c;
  if constexpr (Field) {
    // Summed serially: a reduction's order (and so its last bits, which the chaotic
    // packing amplifies) would depend on the thread count.
    double mx_sum = 0.0, my_sum = 0.0, m_sum = 0.0;
    for (std::int64_t i = 0; i < n; ++i) {
      mx_sum += p_.mass[i] * x_step[i];
      my_sum += p_.mass[i] * y_step[i];
      m_sum += p_.mass[i];
    }
    c.field = field_of_t(t_new);
    c.x_cm = mx_sum / m_sum;
    c.y_cm = my_sum / m_sum;
  }
  const double right_before = right_.displacement, top_before = top_.displacement;
  const double width_before = width(), height_before = height();
  predict_walls<I>();
  const double sigma1_before = sigma1_, sigma2_before = sigma2_;
  sigma1_ = sigma1_of_t(t_new);
  sigma2_ = sigma2_of_t(t_new);
  // Rebuild the neighbour list when a disk may have moved into a pair's cut-off.
  if (4.0 * max_disp2 > skin_ * skin_) build_neighbour_list(x_step, y_step);

  // 2, 3. Pair forces, then per disk walls, field and correction.
  c.dt = dt_;
  c.predict_next = fused;
  c.fused_polynomial = fused_polynomial();
  c.k_n = scene_.contact.k_n;
  c.k_t = scene_.contact.k_t;
  c.mu_over_k_t = scene_.contact.k_t > 0.0 ? scene_.contact.friction / scene_.contact.k_t : 0.0;
  c.nu = scene_.contact.damping_rate;
  c.f_floor = scene_.contact.allow_attraction ? -std::numeric_limits<double>::infinity() : 0.0;
  c.x_right = width();
  c.y_top = height();
  c.v_right = right_.v;
  c.v_top = top_.v;
  detail::StepTally tally;
  if (threads == 1) {
    forces_and_correct<I, L, Friction, Field, Ledger>(c, blocks_[0], tally);
  } else {
    for (Block& block : blocks_) block.tally = detail::StepTally{};
#pragma omp parallel num_threads(threads)
    {
      const int id = omp_get_thread_num(), count = omp_get_num_threads();
      for (int b = id; b < threads; b += count)
        cross_forces<I, L, Friction, Ledger>(c, blocks_[b], blocks_[b].tally);
#pragma omp barrier
      for (int b = id; b < threads; b += count)
        forces_and_correct<I, L, Friction, Field, Ledger>(c, blocks_[b], blocks_[b].tally);
    }
    for (const Block& block : blocks_) tally.add(block.tally);
  }

  if (fused) {
    // The corrector pass wrote the next prediction's positions into the state's arrays and
    // left this step's (velocity Verlet corrects no position) in next_x_, next_y_.
    std::swap(p_.x, next_x_);
    std::swap(p_.y, next_y_);
    next_max_disp2_ = tally.max_disp2;
  }
  predicted_ = fused;

  // 4. Walls.
  correct_walls<I, Ledger>(c, tally);

  // 5. Ledger and counters.
  if constexpr (Ledger) {
    // Work of the applied stresses, trapezoidal in stress and wall length.
    ledger_.wall_work += -0.5 * (sigma1_before + sigma1_) * 0.5 * (height_before + height()) *
                         (right_.displacement - right_before);
    ledger_.wall_work += -0.5 * (sigma2_before + sigma2_) * 0.5 * (width_before + width()) *
                         (top_.displacement - top_before);
    ledger_.frictional_dissipation += tally.fric_loss;
    ledger_.viscous_dissipation += tally.visc_loss + tally.wall_visc;
  }
  counters_.contacts = tally.contacts;
  counters_.sliding = tally.sliding;
  counters_.made += tally.made;
  counters_.broken += tally.broken;
  if (tally.contacts > 0)
    counters_.max_sliding_fraction = std::max(counters_.max_sliding_fraction,
                                              static_cast<double>(tally.sliding) / tally.contacts);
  ++steps_;
  time_ = t_new;

  failure_kind_ = detail::kNone;
  if (tally.failed_pair != detail::kNoIndex) {
    failure_kind_ = detail::kCentreInside;
    failed_pair_ = tally.failed_pair;
  } else if (tally.particle_kind != detail::kNone) {
    failure_kind_ = tally.particle_kind;
    failed_particle_ = tally.failed_particle;
  } else if (!(width() > 0.0 && height() > 0.0 && std::isfinite(width() + height()) &&
               width() < 1e3 * right_.origin && height() < 1e3 * top_.origin)) {
    failure_kind_ = detail::kWallBox;
  }
}

// ---- Selection -----------------------------------------------------------------------------

namespace {
/// Calls f(std::bool_constant<b>{}): turns a run-time flag into a template argument.
template <class F>
auto with_flag(bool b, F&& f) {
  return b ? f(std::true_type{}) : f(std::false_type{});
}
/// The flag carried by with_flag's argument (captured by reference in nested lambdas).
template <class T>
constexpr bool flag_of = std::remove_reference_t<T>::value;
}  // namespace

System::StepFn System::step_for(bool gear, bool area, bool friction, bool field, bool ledger) {
  // The energy ledger is off under a central field (advance), so the 8 instantiations with
  // both are never compiled: 24 of the 32 combinations exist.
  return with_flag(gear, [&](auto g) {
    return with_flag(area, [&](auto a) {
      return with_flag(friction, [&](auto f) {
        return with_flag(field, [&](auto fd) {
          return with_flag(ledger && !field, [&](auto ld) -> StepFn {
            constexpr IntegratorKind I =
                flag_of<decltype(g)> ? IntegratorKind::gear5 : IntegratorKind::velocity_verlet;
            constexpr NormalLaw L =
                flag_of<decltype(a)> ? NormalLaw::overlap_area : NormalLaw::linear;
            constexpr bool F = flag_of<decltype(f)>, Fd = flag_of<decltype(fd)>,
                           Ld = flag_of<decltype(ld)>;
            if constexpr (Fd && Ld) {
              return nullptr;
            } else {
              return &System::step_impl<I, L, F, Fd, Ld>;
            }
          });
        });
      });
    });
  });
}

}  // namespace shakedown::dem
