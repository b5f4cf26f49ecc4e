#include "magnetics/magnet_config.h"

#include <cmath>
#include <limits>
#include <set>

#include "core/error.h"
#include "magnetics/magnet_assembly.h"

namespace magbrush {
namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
// Remanence range: 0 (unmagnetised) up to 2 T (above any NdFeB grade).
constexpr double kMaxRemanence_T = 2.0;
constexpr double kMaxCoercivityRatio = 10.0;

[[noreturn]] void bad(const std::string& pointer, const std::string& message) {
  throw Error(Code::kInvalidInput, message, Where{.pointer = pointer});
}

void require_object(const nlohmann::json& j, const std::string& pointer,
                    const std::set<std::string>& allowed) {
  if (!j.is_object()) bad(pointer, "must be a JSON object, got " + j.dump());
  for (const auto& [key, value] : j.items()) {
    if (allowed.count(key) == 0) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      bad(pointer + "/" + key, "unknown key '" + key + "' (allowed: " + list + ")");
    }
  }
}

double get_number(const nlohmann::json& j, const std::string& key, const std::string& pointer,
                  double fallback) {
  if (!j.contains(key)) return fallback;
  const auto& v = j.at(key);
  if (!v.is_number()) bad(pointer + "/" + key, key + " must be a number, got " + v.dump());
  return v.get<double>();
}

std::string get_string(const nlohmann::json& j, const std::string& key,
                       const std::string& pointer, const std::string& fallback) {
  if (!j.contains(key)) return fallback;
  const auto& v = j.at(key);
  if (!v.is_string()) bad(pointer + "/" + key, key + " must be a string, got " + v.dump());
  return v.get<std::string>();
}

Polarity get_polarity(const nlohmann::json& j, const std::string& pointer, Polarity fallback) {
  const std::string s = get_string(j, "polarity", pointer, fallback == Polarity::kNorth ? "N" : "S");
  if (s == "N") return Polarity::kNorth;
  if (s == "S") return Polarity::kSouth;
  bad(pointer + "/polarity", "polarity = \"" + s + "\" must be \"N\" or \"S\"");
}

BlockShape get_shape(const nlohmann::json& j, const std::string& pointer, BlockShape fallback) {
  const std::string s =
      get_string(j, "shape", pointer, fallback == BlockShape::kWedge ? "wedge" : "rectangle");
  if (s == "wedge") return BlockShape::kWedge;
  if (s == "rectangle") return BlockShape::kRectangle;
  bad(pointer + "/shape", "shape = \"" + s + "\" must be \"rectangle\" or \"wedge\"");
}

const char* polarity_name(Polarity p) { return p == Polarity::kNorth ? "N" : "S"; }
const char* shape_name(BlockShape s) { return s == BlockShape::kWedge ? "wedge" : "rectangle"; }

PoleConfig make_pole(const char* name, double angle_deg, Polarity polarity, double width_m) {
  PoleConfig p;
  p.name = name;
  p.angle_deg = angle_deg;
  p.polarity = polarity;
  p.width_m = width_m;
  return p;
}

PoleConfig parse_pole(const nlohmann::json& j, const std::string& ptr) {
  require_object(j, ptr,
                 {"name", "angle_deg", "polarity", "width_m", "height_m", "outer_radius_m",
                  "remanence_T", "shape"});
  for (const char* key : {"name", "angle_deg", "polarity"})
    if (!j.contains(key)) bad(ptr + "/" + key, std::string("a pole needs '") + key + "'");
  PoleConfig p;
  p.name = get_string(j, "name", ptr, "");
  p.angle_deg = get_number(j, "angle_deg", ptr, p.angle_deg);
  p.polarity = get_polarity(j, ptr, p.polarity);
  p.width_m = get_number(j, "width_m", ptr, p.width_m);
  p.height_m = get_number(j, "height_m", ptr, p.height_m);
  p.outer_radius_m = get_number(j, "outer_radius_m", ptr, p.outer_radius_m);
  p.remanence_T = get_number(j, "remanence_T", ptr, p.remanence_T);
  p.shape = get_shape(j, ptr, p.shape);
  return p;
}

double max_corner_radius(const MagnetBlock& b, const Vec3& centre) {
  double r = 0.0;
  for (const Vec2& v : b.vertices_m()) r = std::max(r, (v - Vec2(centre.x(), centre.y())).norm());
  return r;
}
}  // namespace

double MagnetConfig::counter_remanence_T() const {
  for (const PoleConfig& p : magnet_roll.poles)
    if (p.name == counter_magnet.reference_pole) return counter_magnet.coercivity_ratio * p.remanence_T;
  throw Error(Code::kInvalidInput,
              "counter magnet reference_pole '" + counter_magnet.reference_pole +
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

MagnetConfig parse_magnet_config(const nlohmann::json& section, const RollGeometry& geometry,
                                 const std::string& pointer) {
  require_object(section, pointer, {"magnet_roll", "counter_magnet"});
  MagnetConfig c = default_magnet_config();
  if (section.contains("magnet_roll")) {
    const std::string ptr = pointer + "/magnet_roll";
    const auto& mr = section.at("magnet_roll");
    require_object(mr, ptr, {"poles"});
    if (mr.contains("poles")) {
      const auto& poles = mr.at("poles");
      if (!poles.is_array() || poles.empty())
        bad(ptr + "/poles", "poles must be a non-empty array of pole objects, got " + poles.dump());
      c.magnet_roll.poles.clear();
      for (std::size_t i = 0; i < poles.size(); ++i)
        c.magnet_roll.poles.push_back(parse_pole(poles[i], ptr + "/poles/" + std::to_string(i)));
    }
  }
  if (section.contains("counter_magnet")) {
    const std::string ptr = pointer + "/counter_magnet";
    const auto& j = section.at("counter_magnet");
    require_object(j, ptr,
                   {"installed", "angle_deg", "coercivity_ratio", "reference_pole", "width_m",
                    "height_m", "depth_below_surface_m", "polarity", "shape"});
    CounterMagnetConfig& m = c.counter_magnet;
    if (j.contains("installed")) {
      if (!j.at("installed").is_boolean())
        bad(ptr + "/installed", "installed must be true or false, got " + j.at("installed").dump());
      m.installed = j.at("installed").get<bool>();
    }
    m.angle_deg = get_number(j, "angle_deg", ptr, m.angle_deg);
    m.coercivity_ratio = get_number(j, "coercivity_ratio", ptr, m.coercivity_ratio);
    m.reference_pole = get_string(j, "reference_pole", ptr, m.reference_pole);
    m.width_m = get_number(j, "width_m", ptr, m.width_m);
    m.height_m = get_number(j, "height_m", ptr, m.height_m);
    m.depth_below_surface_m = get_number(j, "depth_below_surface_m", ptr, m.depth_below_surface_m);
    m.polarity = get_polarity(j, ptr, m.polarity);
    m.shape = get_shape(j, ptr, m.shape);
  }
  validate_magnet_config(c, geometry, pointer);
  return c;
}

void validate_magnet_config(const MagnetConfig& c, const RollGeometry& geometry,
                            const std::string& pointer) {
  const std::string roll_ptr = pointer + "/magnet_roll/poles";
  if (c.magnet_roll.poles.empty()) bad(roll_ptr, "the magnet roll needs at least one pole");
  std::set<std::string> names;
  for (std::size_t i = 0; i < c.magnet_roll.poles.size(); ++i) {
    const PoleConfig& p = c.magnet_roll.poles[i];
    const std::string ptr = roll_ptr + "/" + std::to_string(i);
    if (p.name.empty()) bad(ptr + "/name", "a pole name must not be empty");
    if (!names.insert(p.name).second)
      bad(ptr + "/name", "pole name '" + p.name + "' is used twice; names must be unique");
    require_range("angle_deg", p.angle_deg, -360.0, 360.0, ptr + "/angle_deg");
    require_positive("width_m", p.width_m, ptr + "/width_m");
    require_range("outer_radius_m", p.outer_radius_m, 0.0, geometry.magnet_roll_radius_m,
                  ptr + "/outer_radius_m");
    require_positive("height_m", p.height_m, ptr + "/height_m");
    if (p.height_m >= p.outer_radius_m)
      bad(ptr + "/height_m", "height_m = " + std::to_string(p.height_m) +
                                 " must be below outer_radius_m = " +
                                 std::to_string(p.outer_radius_m) +
                                 " (the block would cross the roll centre)");
    require_range("remanence_T", p.remanence_T, 0.0, kMaxRemanence_T, ptr + "/remanence_T");
  }
  const CounterMagnetConfig& m = c.counter_magnet;
  const std::string cptr = pointer + "/counter_magnet";
  require_range("angle_deg", m.angle_deg, -90.0, 90.0, cptr + "/angle_deg");
  require_range("coercivity_ratio", m.coercivity_ratio, 0.0, kMaxCoercivityRatio,
                cptr + "/coercivity_ratio");
  require_positive("width_m", m.width_m, cptr + "/width_m");
  require_positive("height_m", m.height_m, cptr + "/height_m");
  require_range("depth_below_surface_m", m.depth_below_surface_m, 0.0,
                geometry.development_roll_radius_m - m.height_m, cptr + "/depth_below_surface_m");
  if (m.installed) {
    if (names.count(m.reference_pole) == 0)
      bad(cptr + "/reference_pole",
          "reference_pole = '" + m.reference_pole + "' is not the name of a magnet-roll pole");
    require_range("remanence of the counter magnet (coercivity_ratio x reference remanence_T)",
                  c.counter_remanence_T(), 0.0, kMaxRemanence_T, cptr + "/coercivity_ratio");
  }

  // Geometry: inside the rolls and no overlaps (the blocks as the field model builds them).
  const std::vector<MagnetBlock> blocks = make_magnet_blocks(c, geometry, true);
  const std::size_t npoles = c.magnet_roll.poles.size();
  for (std::size_t i = 0; i < blocks.size(); ++i) {
    const bool counter = i >= npoles;
    const std::string ptr = counter ? cptr : roll_ptr + "/" + std::to_string(i);
    const double r = max_corner_radius(
        blocks[i], counter ? geometry.development_roll_centre_m() : geometry.magnet_roll_centre_m());
    const double limit =
        counter ? geometry.development_roll_radius_m : geometry.magnet_roll_radius_m;
    if (r > limit * (1.0 + 1e-12))
      bad(ptr + "/width_m",
          "magnet '" + blocks[i].name() + "' sticks out of its roll: a corner is at r = " +
              std::to_string(r * 1e3) + " mm, beyond the " +
              (counter ? "development-roll radius " : "magnet sleeve radius ") +
              std::to_string(limit * 1e3) + " mm (reduce width_m or outer_radius_m)");
    for (std::size_t k = 0; k < i; ++k) {
      if (blocks_overlap(blocks[i], blocks[k]))
        bad(ptr, "magnets '" + blocks[k].name() + "' and '" + blocks[i].name() +
                     "' overlap; move them apart (angle_deg) or make them narrower (width_m)"
                     " or shorter (height_m)");
    }
  }
}

nlohmann::json to_json(const MagnetConfig& c) {
  nlohmann::json poles = nlohmann::json::array();
  for (const PoleConfig& p : c.magnet_roll.poles) {
    poles.push_back({{"name", p.name},
                     {"angle_deg", p.angle_deg},
                     {"polarity", polarity_name(p.polarity)},
                     {"width_m", p.width_m},
                     {"height_m", p.height_m},
                     {"outer_radius_m", p.outer_radius_m},
                     {"remanence_T", p.remanence_T},
                     {"shape", shape_name(p.shape)}});
  }
  const CounterMagnetConfig& m = c.counter_magnet;
  return {{"magnet_roll", {{"poles", poles}}},
          {"counter_magnet",
           {{"installed", m.installed},
            {"angle_deg", m.angle_deg},
            {"coercivity_ratio", m.coercivity_ratio},
            {"reference_pole", m.reference_pole},
            {"width_m", m.width_m},
            {"height_m", m.height_m},
            {"depth_below_surface_m", m.depth_below_surface_m},
            {"polarity", polarity_name(m.polarity)},
            {"shape", shape_name(m.shape)}}}};
}

}  // namespace magbrush
