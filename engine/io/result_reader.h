// ResultReader: reads back what ResultWriter wrote (docs/results.md), for `magbrush render`
// and for tests and tools. Read-only; the file stays open for the reader's lifetime.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/vec.h"
#include "io/hdf5_file.h"
#include "io/result_writer.h"

namespace magbrush {

struct SnapshotView {
  std::int64_t index = 0;  // row in the snapshot series
  std::int64_t step = 0;
  double time_s = 0.0;
  std::vector<Vec3> position_m;
  std::vector<Vec3> velocity_m_per_s;  // empty when the result holds no velocities
  std::vector<double> radius_m;
};

struct PotentialView {
  std::int64_t step = 0;
  double time_s = 0.0;
  Grid2DInfo grid;
  std::vector<double> potential_V;  // [ny][nx]
};

class ResultReader {
 public:
  // Opens `path`. Throws Error(kIo) when it cannot be read or is not a magbrush result.
  explicit ResultReader(const std::string& path);

  // "complete", "running" (an unfinished temporary file) or "failed".
  std::string status() const;
  nlohmann::json job_spec() const;
  nlohmann::json summary() const;  // empty object when the run did not finish

  std::int64_t snapshot_count() const;
  // Snapshot `k`; negative k counts from the end (-1 = the last). Throws Error(kInvalidInput)
  // for k out of range.
  SnapshotView snapshot(std::int64_t k) const;
  // The potential snapshot closest in time to `time_s`; nullopt when there is none.
  std::optional<PotentialView> potential_near(double time_s) const;

  const H5File& file() const { return file_; }

 private:
  H5File file_;
};

}  // namespace magbrush
