#include "io/checkpoint.h"

#include "core/error.h"

namespace magbrush {
namespace {

std::span<const double> flat(const std::vector<Vec3>& v) {
  // Vec3 (Eigen::Vector3d) is three contiguous doubles without padding.
  static_assert(sizeof(Vec3) == 3 * sizeof(double));
  return {v.empty() ? nullptr : v.front().data(), 3 * v.size()};
}

std::vector<Vec3> vec3s(const std::vector<double>& flat_values) {
  std::vector<Vec3> out(flat_values.size() / 3);
  for (std::size_t i = 0; i < out.size(); ++i) {
    out[i] = Vec3(flat_values[3 * i], flat_values[3 * i + 1], flat_values[3 * i + 2]);
  }
  return out;
}

// Writes an extendable dataset of rows x inner values, creating or resizing it.
void put(H5Group& g, const std::string& name, std::span<const double> data, hsize_t inner,
         const std::string& units) {
  const hsize_t rows = inner == 0 ? 0 : data.size() / inner;
  if (!g.contains(name)) {
    std::vector<hsize_t> in;
    if (inner > 1) in.push_back(inner);
    H5Dataset d = g.create_extendable(name, H5Group::ElementType::kDouble, in, 1024);
    if (!units.empty()) d.set_units(units);
  }
  g.open_dataset(name).replace(data, rows);
}

void put(H5Group& g, const std::string& name, std::span<const std::int64_t> data, hsize_t inner) {
  const hsize_t rows = data.size() / inner;
  if (!g.contains(name)) {
    std::vector<hsize_t> in;
    if (inner > 1) in.push_back(inner);
    g.create_extendable(name, H5Group::ElementType::kInt64, in, 1024);
  }
  g.open_dataset(name).replace(data, rows);
}

[[noreturn]] void bad(const std::string& what) {
  throw Error(Code::kInvalidInput, "checkpoint: " + what, Where{.model = "checkpoint"});
}

}  // namespace

void write_checkpoint(H5Group& parent, const Checkpoint& c) {
  const std::size_t n = c.position_m.size();
  if (c.velocity_m_per_s.size() != n || c.angular_velocity_rad_per_s.size() != n ||
      c.radius_m.size() != n || c.id.size() != n) {
    bad("per-particle arrays differ in length (" + std::to_string(n) + " positions)");
  }
  if (c.contact_pairs.size() != 2 * c.contact_tangential_m.size()) {
    bad(std::to_string(c.contact_pairs.size()) + " contact pair indices for " +
        std::to_string(c.contact_tangential_m.size()) + " tangential displacements");
  }
  H5Group g = parent.require_group("checkpoint");
  // Incomplete until the last write: a crash in the middle leaves complete = 0.
  g.set_attribute("complete", std::int64_t{0});
  g.set_attribute("step", c.step);
  g.set_attribute("time_s", c.time_s);
  g.set_attribute("rng_state", c.rng_state);
  put(g, "id", c.id, 1);
  put(g, "position", flat(c.position_m), 3, "m");
  put(g, "velocity", flat(c.velocity_m_per_s), 3, "m s-1");
  put(g, "angular_velocity", flat(c.angular_velocity_rad_per_s), 3, "rad s-1");
  put(g, "radius", c.radius_m, 1, "m");
  put(g, "contact_pairs", c.contact_pairs, 2);
  put(g, "contact_tangential", flat(c.contact_tangential_m), 3, "m");
  H5Group extra = g.require_group("extra");
  for (const std::string& name : extra.members()) {
    if (c.extra.count(name) == 0) extra.remove(name);
  }
  for (const auto& [name, values] : c.extra) put(extra, name, values, 1, "");
  g.set_attribute("complete", std::int64_t{1});
}

bool has_checkpoint(const H5Group& parent) {
  if (!parent.contains("checkpoint")) return false;
  const H5Group g = parent.open_group("checkpoint");
  return g.has_attribute("complete") && g.attribute_int64("complete") == 1;
}

Checkpoint read_checkpoint(const H5Group& parent) {
  if (!has_checkpoint(parent)) {
    throw Error(Code::kIo, "no complete checkpoint in '" + parent.file_name() + "'",
                Where{.model = "checkpoint"});
  }
  const H5Group g = parent.open_group("checkpoint");
  Checkpoint c;
  c.step = g.attribute_int64("step");
  c.time_s = g.attribute_double("time_s");
  c.rng_state = g.attribute_string("rng_state");
  c.id = g.read_int64s("id");
  c.position_m = vec3s(g.read_doubles("position"));
  c.velocity_m_per_s = vec3s(g.read_doubles("velocity"));
  c.angular_velocity_rad_per_s = vec3s(g.read_doubles("angular_velocity"));
  c.radius_m = g.read_doubles("radius");
  c.contact_pairs = g.read_int64s("contact_pairs");
  c.contact_tangential_m = vec3s(g.read_doubles("contact_tangential"));
  const H5Group extra = g.open_group("extra");
  for (const std::string& name : extra.members()) c.extra[name] = extra.read_doubles(name);
  return c;
}

}  // namespace magbrush
