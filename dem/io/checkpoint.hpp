#pragma once
/// @file
/// Checkpoints of a cyclic run (docs/dem.md "Checkpoints and --resume"). `dem run` and
/// `dem sweep` write one every output.checkpoint_every_cycles closed cycles beside the
/// run's output; `--resume` continues a killed run from the last one and ends with the
/// same /history, /cycles and final state, bit for bit, as a run that never stopped.
///
/// A checkpoint is one HDF5 file written by io::H5Writer: built in memory, written to
/// `<path>.partial` and renamed over the previous checkpoint, so a SIGKILL at any moment
/// leaves the previous checkpoint or the new one, never a torn one. Layout:
///   /meta            kind = "dem run checkpoint", program, cycles_done; text `scene`
///                    (the resolved scene the run was started with)
///   /run             RunCheckpoint's scalars as attributes; /run/history, /run/cycles
///                    (the tables so far), /run/snapshots (as in the run file), and
///                    /run/preparation (attributes: the sample's report)
///   /state           SystemState's scalars as attributes (time, step count, dt, walls,
///                    ledger, counters); /state/particles (every per-disk array, including
///                    the accelerations and Gear derivatives), /state/pairs (the neighbour
///                    list in pair order with ξ, the last tangential velocity, damping,
///                    contact and sliding flags), /state/build (centres at the list build)
/// Every floating-point number is stored as float64, so the state is restored exactly.
/// Integrity: the file carries the digest of all its bytes (io::H5Writer's trailer) and
/// /meta scene_digest, the digest of /meta/scene; read_checkpoint refuses a checkpoint whose
/// digests do not match (or that has none), so a damaged one is never resumed from.

#include <string>

#include "dem/protocols/biaxial.hpp"
#include "dem/scene/scene.hpp"

namespace shakedown::dem {

/// The checkpoint of a run written to `output`: `<output without .h5>.checkpoint.h5`.
std::string checkpoint_path(const std::string& output);

/// Writes `checkpoint` of a run of `scene` to `path` atomically (see the file comment).
void write_checkpoint(const std::string& path, const Scene& scene, const RunCheckpoint& checkpoint);

/// Reads a checkpoint and checks that it continues a run of `scene`: its digests must match
/// (see the file comment), the resolved scenes must agree in every key except
/// output.checkpoint_every_cycles and output.progress_seconds, and the program version must
/// be this one. Throws Error (bad input) naming the file and the reason: the digest that
/// does not match, the first key that differs, or the damaged object.
RunCheckpoint read_checkpoint(const std::string& path, const Scene& scene);

/// Where `--resume` finds a run that writes `output`.
enum class ResumeState {
  finished,   ///< `output` holds a finished run of this scene (complete, collapsed or failed)
  resumable,  ///< not finished, and its checkpoint exists
  fresh,      ///< neither: the run starts from the beginning
};

/// Looks at `output` and its checkpoint. A run is finished when `output` reads as a DEM
/// run file whose status is not "interrupted …"; throws Error (bad input) if that run is of
/// another scene (comparing as read_checkpoint does). An unreadable `output` counts as not
/// finished (the run is redone).
ResumeState resume_state(const std::string& output, const Scene& scene);

/// The resolved scene as a checkpoint compares it: to_toml without the source comment and
/// with the keys that do not change a run's results (checkpoint interval, progress
/// interval) at fixed values.
std::string resume_scene_text(const Scene& scene);

}  // namespace shakedown::dem
