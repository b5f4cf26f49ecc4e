#include "magnetics/magnet_config.h"

#include <algorithm>
#include <set>
#include <utility>

#include "core/number_text.h"
#include "magnetics/magnet_assembly.h"

namespace magbrush {
namespace {

std::string num(double v) { return number_text(v, 10); }

[[noreturn]] void pole_fault(std::size_t pole, const char* member, const std::string& message) {
  throw MagnetConfigError({MagnetFault::Part::kPole, pole, member}, message);
}

[[noreturn]] void counter_fault(const char* member, const std::string& message) {
  throw MagnetConfigError({MagnetFault::Part::kCounterMagnet, 0, member}, message);
}

PoleConfig make_pole(const char* name, double angle_deg, Polarity polarity, double width_m) {
  PoleConfig p;
  p.name = name;
  p.angle_deg = angle_deg;
  p.polarity = polarity;
  p.width_m = width_m;
  return p;
}

double max_corner_radius(const MagnetBlock& b, const Vec3& centre) {
  double r = 0.0;
  for (const Vec2& v : b.vertices_m()) r = std::max(r, (v - Vec2(centre.x(), centre.y())).norm());
  return r;
}

}  // namespace

MagnetConfigError::MagnetConfigError(MagnetFault fault, const std::string& message)
    : Error(Code::kInvalidInput, message), fault_(std::move(fault)) {}

double MagnetConfig::counter_remanence_T() const {
  for (const PoleConfig& p : magnet_roll.poles)
    if (p.name == counter_magnet.reference_pole)
      return counter_magnet.coercivity_ratio * p.remanence_T;
  throw Error(Code::kInvalidInput, "counter magnet reference_pole '" +
                                       counter_magnet.reference_pole +
                                       "' is not a magnet-roll pole");
}

MagnetRollConfig default_magnet_roll() {
  MagnetRollConfig r;
  const Polarity N = Polarity::kNorth, S = Polarity::kSouth;
  r.poles = {make_pole("N2", 0.0, N, 4.5e-3),   make_pole("S1", 55.0, S, 5.0e-3),
             make_pole("N1", 110.0, N, 5.0e-3), make_pole("S2", 165.0, S, 5.0e-3),
             make_pole("S3", 215.0, S, 5.0e-3), make_pole("N3", 265.0, N, 5.0e-3),
             make_pole("S4", 310.0, S, 5.0e-3)};
  return r;
}

MagnetConfig default_magnet_config() {
  MagnetConfig c;
  c.magnet_roll = default_magnet_roll();
  return c;
}

void validate_magnet_config(const MagnetConfig& c, const RollGeometry& geometry) {
  if (c.magnet_roll.poles.empty()) {
    throw MagnetConfigError({}, "the magnet roll needs at least one pole");
  }
  std::set<std::string> names;
  for (std::size_t i = 0; i < c.magnet_roll.poles.size(); ++i) {
    const PoleConfig& p = c.magnet_roll.poles[i];
    if (!names.insert(p.name).second)
      pole_fault(i, "name", "pole name '" + p.name + "' is used twice; names must be unique");
    if (p.outer_radius_m > geometry.magnet_roll_radius_m)
      pole_fault(i, "outer_radius_m",
                 "outer_radius_m = " + num(p.outer_radius_m) +
                     " m is beyond the magnet sleeve radius " + num(geometry.magnet_roll_radius_m) +
                     " m (allowed: [0, " + num(geometry.magnet_roll_radius_m) + "])");
    if (p.height_m >= p.outer_radius_m)
      pole_fault(i, "height_m",
                 "height_m = " + num(p.height_m) + " m must be below outer_radius_m = " +
                     num(p.outer_radius_m) + " m (the block would cross the roll centre)");
  }
  const CounterMagnetConfig& m = c.counter_magnet;
  const double max_depth = geometry.development_roll_radius_m - m.height_m;
  if (m.depth_below_surface_m > max_depth)
    counter_fault("depth_below_surface_m",
                  "depth_below_surface_m = " + num(m.depth_below_surface_m) +
                      " m is outside the allowed range [0, " + num(max_depth) +
                      "] (development-roll radius minus height_m)");
  if (m.installed) {
    if (names.count(m.reference_pole) == 0)
      counter_fault("reference_pole", "reference_pole = '" + m.reference_pole +
                                          "' is not the name of a magnet-roll pole");
    const double remanence = c.counter_remanence_T();
    if (remanence > kMaxRemanence_T)
      counter_fault("coercivity_ratio",
                    "the counter magnet's remanence coercivity_ratio x remanence_T of '" +
                        m.reference_pole + "' = " + num(remanence) +
                        " T is outside the allowed range [0, " + num(kMaxRemanence_T) + "]");
  }

  // Inside the rolls and no overlaps (the blocks as the field model builds them).
  const std::vector<MagnetBlock> blocks = make_magnet_blocks(c, geometry, true);
  const std::size_t npoles = c.magnet_roll.poles.size();
  for (std::size_t i = 0; i < blocks.size(); ++i) {
    const bool counter = i >= npoles;
    const double r = max_corner_radius(blocks[i], counter ? geometry.development_roll_centre_m()
                                                          : geometry.magnet_roll_centre_m());
    const double limit =
        counter ? geometry.development_roll_radius_m : geometry.magnet_roll_radius_m;
    const auto fail = [&](const char* member, const std::string& message) {
      if (counter) counter_fault(member, message);
      pole_fault(i, member, message);
    };
    if (r > limit * (1.0 + 1e-12))
      fail("width_m", "magnet '" + blocks[i].name() +
                          "' sticks out of its roll: a corner is at r = " + num(r * 1e3) +
                          " mm, beyond the " +
                          (counter ? "development-roll radius " : "magnet sleeve radius ") +
                          num(limit * 1e3) + " mm (reduce width_m or outer_radius_m)");
    for (std::size_t k = 0; k < i; ++k) {
      if (blocks_overlap(blocks[i], blocks[k]))
        fail("", "magnets '" + blocks[k].name() + "' and '" + blocks[i].name() +
                     "' overlap; move them apart (angle_deg) or make them narrower (width_m)"
                     " or shorter (height_m)");
    }
  }
}

}  // namespace magbrush
