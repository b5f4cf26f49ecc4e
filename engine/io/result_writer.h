// ResultWriter: the HDF5 result of one run, in the H5MD 1.1 layout (docs/results.md).
//
//   ResultWriter w(result_path, header);            // creates <result_path>.tmp-<pid>
//   w.append_snapshot(step, t, particles);          // particles/carriers/...
//   w.append_scalar("carriers_in_nip", step, t, n, "");   // observables/...
//   write_sampled_field(w.fields(), ...);           // fields/... (io/field_grid_writer.h)
//   w.write_checkpoint(c);                          // checkpoint/ (replaced each time)
//   w.finish(summary);                              // parameters/summary, rename, XDMF sidecar
//
// Nothing appears at `result_path` before finish(): a writer destroyed without finish() or
// fail() removes its temporary file. fail(error) keeps the partial data as
// `<result_path>.failed.h5` with the error recorded, so a failed run never looks valid; when
// the error is a full disk (is_no_space_left), or the record cannot be written, fail() removes
// the temporary file instead and keeps nothing.
// An interrupted run resumes with ResultWriter::resume(): each checkpoint also keeps a copy of
// the file as flushed with it (`<result_path>.resume`; a killed process's live partial file may
// be in any state), the copy is adopted, every time-series row with step >= the checkpoint's
// step is cut, and the engine continues from resumed_from() at that step (what it appends again
// is identical, the engine being deterministic). finish() and fail() remove the copy; a writer
// destroyed without either (a run stopped or killed) leaves it to be resumed.
//
// Time series (H5MD "time-dependent elements"): groups with datasets value [T, ...], step [T]
// (int64) and time [T] (s), extendable along T and chunked. Not thread-safe.
#pragma once

#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>

#include "core/error.h"
#include "io/checkpoint.h"
#include "io/hdf5_file.h"
#include "particles/box.h"
#include "particles/particle_store.h"

namespace magbrush {

// Which optional per-particle arrays the snapshots hold (position, radius and id always).
struct SnapshotContent {
  bool velocity = true;
  bool angular_velocity = true;
  bool magnetic_moment = true;
  bool force = false;
};

struct ResultHeader {
  std::string creator_version;  // magbrush version (h5md/creator)
  std::string creator_git_revision;
  std::string author = "magbrush";  // h5md/author name
  Box box;                          // the simulation box (particles/carriers/box)
  SnapshotContent content;
  int deflate_level = 4;          // gzip level of particle datasets, 0 = none
  nlohmann::json canonical_spec;  // stored as parameters/job_spec (JSON text)
  bool write_xdmf = true;         // finish() writes <stem>.xdmf next to the result
};

// A rectilinear 2D grid in the cross-section (x, y): value (i, j) at
// (x_min_m + i dx_m, y_min_m + j dy_m); stored row-major as [ny][nx].
struct Grid2DInfo {
  std::int64_t nx = 0, ny = 0;
  double x_min_m = 0.0, y_min_m = 0.0, dx_m = 0.0, dy_m = 0.0;
};

class ResultWriter {
 public:
  // Creates the temporary file and writes the h5md header, box and parameters/job_spec.
  ResultWriter(const std::string& result_path, const ResultHeader& header);
  ~ResultWriter();
  ResultWriter(const ResultWriter&) = delete;
  ResultWriter& operator=(const ResultWriter&) = delete;

  // Resumes from the copy of the last checkpoint left for `result_path` (`.resume`); nullptr
  // when there is none or it is not readable. Series rows past the checkpoint's step are cut.
  // The live partial files (`.tmp-*`) of earlier processes are removed.
  static std::unique_ptr<ResultWriter> resume(const std::string& result_path);
  // The checkpoint the writer resumed from (resume() only).
  const std::optional<Checkpoint>& resumed_from() const { return resumed_from_; }

  // One particle snapshot. The particle count must not change between snapshots.
  void append_snapshot(std::int64_t step, double time_s, const ParticleStore& particles);
  // One row of a scalar time series observables/<name> (created with `units` at first use).
  void append_scalar(const std::string& name, std::int64_t step, double time_s, double value,
                     const std::string& units);
  // One row of a vector time series (e.g. a profile over angle bins); fixed length.
  void append_vector(const std::string& name, std::int64_t step, double time_s,
                     std::span<const double> values, const std::string& units);
  // One potential snapshot fields/potential (the grid must not change).
  void append_potential(std::int64_t step, double time_s, const Grid2DInfo& grid,
                        std::span<const double> potential_V);
  // The fields/ group, for writers of static maps (e.g. write_sampled_field).
  H5Group fields();
  // engine/: settings (JSON text and attributes) and timings (attributes, seconds).
  void write_engine(const nlohmann::json& settings, const nlohmann::json& timings_s);
  // Replaces checkpoint/, flushes the file and copies it to `<result_path>.resume`, so that a
  // crash after it can resume.
  void write_checkpoint(const Checkpoint& c);

  // Writes the summary (a flat JSON object: metric -> number, string or boolean) as attributes
  // of parameters/summary and as parameters/summary_json, marks the file complete, renames it
  // to the result path and writes the XDMF sidecar. REQUIRES: not finished or failed.
  void finish(const nlohmann::json& summary);
  // Records the failure (code, message, step) and keeps the file as <result>.failed.h5; on a
  // full disk, removes the temporary file instead. Never throws over `error` (a record that
  // cannot be written removes the file too). After finish() threw writing the XDMF sidecar
  // (the result then removed), does nothing.
  void fail(const Error& error);
  // Closes the partial file and keeps it at its temporary path (<result>.tmp-<pid>), so that
  // resume() of the same result path continues from its last checkpoint (from the checkpoint's
  // copy, `.resume`, which this leaves too): a run stopped for a shutdown (a worker's SIGTERM),
  // not failed. A file without a checkpoint is removed, as is one
  // whose close fails; returns whether it was kept. REQUIRES: not finished or failed.
  bool suspend();
  // Removes the partial file and its checkpoint copy, keeping nothing: for output that is
  // written only to be timed (the full-scene benchmark), never a result. REQUIRES: not
  // finished or failed.
  void discard();

  H5File& file() { return atomic_->file(); }
  const std::string& result_path() const { return result_path_; }
  static std::string failed_path(const std::string& result_path);
  static std::string xdmf_path(const std::string& result_path);

 private:
  struct Resume {};
  ResultWriter(const std::string& result_path, const std::string& partial, Resume);
  H5Group series(const std::string& path, H5Group::ElementType type,
                 const std::vector<hsize_t>& inner, const std::string& units, int deflate);
  void append_time(H5Group& g, std::int64_t step, double time_s);
  void cut_series_after(std::int64_t step);
  void set_status(const std::string& status);

  std::string result_path_;
  std::unique_ptr<AtomicFile> atomic_;
  ResultHeader header_;
  std::int64_t particle_count_ = -1;
  std::optional<Checkpoint> resumed_from_;
  bool done_ = false;
  bool xdmf_failed_ = false;
};

}  // namespace magbrush
