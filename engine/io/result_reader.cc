#include "io/result_reader.h"

#include <cmath>

#include "core/error.h"

namespace magbrush {
namespace {
std::vector<Vec3> vec3s(const std::vector<double>& v) {
  std::vector<Vec3> out(v.size() / 3);
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = Vec3(v[3 * i], v[3 * i + 1], v[3 * i + 2]);
  return out;
}
}  // namespace

ResultReader::ResultReader(const std::string& path) : file_(H5File::open_read_only(path)) {
  if (!file_.has_attribute("magbrush_status") || !file_.contains("h5md")) {
    throw Error(Code::kIo, "'" + path + "' is an HDF5 file but not a magbrush result",
                Where{.model = "result_reader"});
  }
}

std::string ResultReader::status() const { return file_.attribute_string("magbrush_status"); }

nlohmann::json ResultReader::job_spec() const {
  return nlohmann::json::parse(file_.read_string("parameters/job_spec"));
}

nlohmann::json ResultReader::summary() const {
  if (!file_.contains("parameters/summary_json")) return nlohmann::json::object();
  return nlohmann::json::parse(file_.read_string("parameters/summary_json"));
}

std::int64_t ResultReader::snapshot_count() const {
  if (!file_.contains("particles/carriers/position/step")) return 0;
  return static_cast<std::int64_t>(
      file_.open_dataset("particles/carriers/position/step").shape().at(0));
}

SnapshotView ResultReader::snapshot(std::int64_t k) const {
  const std::int64_t n = snapshot_count();
  const std::int64_t index = k < 0 ? n + k : k;
  if (index < 0 || index >= n) {
    throw Error(Code::kInvalidInput,
                "snapshot " + std::to_string(k) + " does not exist: the result holds " +
                    std::to_string(n) + " snapshots (0.." + std::to_string(n - 1) +
                    ", or -1 for the last)",
                Where{.model = "result_reader"});
  }
  const auto row = static_cast<hsize_t>(index);
  const H5Group c = file_.open_group("particles/carriers");
  SnapshotView s;
  s.index = index;
  s.step = c.read_int64s("position/step").at(row);
  s.time_s = c.read_doubles("position/time").at(row);
  s.position_m = vec3s(c.open_dataset("position/value").read_row_doubles(row));
  if (c.contains("velocity/value")) {
    s.velocity_m_per_s = vec3s(c.open_dataset("velocity/value").read_row_doubles(row));
  }
  s.radius_m = c.open_dataset("radius/value").read_row_doubles(row);
  return s;
}

std::optional<PotentialView> ResultReader::potential_near(double time_s) const {
  if (!file_.contains("fields/potential/value")) return std::nullopt;
  const H5Group g = file_.open_group("fields/potential");
  const std::vector<double> times = g.read_doubles("time");
  if (times.empty()) return std::nullopt;
  std::size_t best = 0;
  for (std::size_t i = 1; i < times.size(); ++i) {
    if (std::abs(times[i] - time_s) < std::abs(times[best] - time_s)) best = i;
  }
  PotentialView p;
  p.step = g.read_int64s("step").at(best);
  p.time_s = times[best];
  p.grid = {g.attribute_int64("nx"),       g.attribute_int64("ny"),
            g.attribute_double("x_min_m"), g.attribute_double("y_min_m"),
            g.attribute_double("dx_m"),    g.attribute_double("dy_m")};
  p.potential_V = g.open_dataset("value").read_row_doubles(best);
  return p;
}

}  // namespace magbrush
