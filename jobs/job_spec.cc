// Job spec parsing. Each section is a table of fields; one table gives the parser, the
// canonical JSON, the JSON Schema and the Markdown reference, so they cannot disagree. The
// `magnets` section is parsed by magnetics/magnet_config.h; its schema fragment is written out
// below and tested against that parser. Checks across fields (check_consistency) are code.
#include "jobs/job_spec.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>

#include "core/error.h"

namespace magbrush {
namespace {

using nlohmann::json;

constexpr double kInf = std::numeric_limits<double>::infinity();
// Largest integer a JSON number keeps exactly in every implementation (IEEE double).
constexpr std::int64_t kMaxSafeInteger = (std::int64_t{1} << 53) - 1;

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

// A JSON value for messages, shortened.
std::string shown(const json& v) {
  std::string s = v.dump();
  if (s.size() > 60) s = s.substr(0, 57) + "...";
  return s;
}

std::string escape_token(const std::string& key) {
  std::string out;
  for (char c : key) {
    if (c == '~') {
      out += "~0";
    } else if (c == '/') {
      out += "~1";
    } else {
      out += c;
    }
  }
  return out;
}

[[noreturn]] void invalid(const std::string& pointer, const std::string& message) {
  throw Error(Code::kInvalidInput, message, Where{.pointer = pointer});
}

// An interval of allowed values; open ends are exclusive.
struct Range {
  double lo = -kInf;
  double hi = kInf;
  bool lo_open = false;
  bool hi_open = false;

  bool contains(double v) const {
    return (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
  }
  std::string text() const {
    return std::string(lo_open ? "(" : "[") + num(lo) + ", " + num(hi) + (hi_open ? ")" : "]");
  }
  void to_schema(json& j) const {
    if (std::isfinite(lo)) j[lo_open ? "exclusiveMinimum" : "minimum"] = lo;
    if (std::isfinite(hi)) j[hi_open ? "exclusiveMaximum" : "maximum"] = hi;
  }
};
Range closed(double lo, double hi) { return {lo, hi, false, false}; }
Range above(double lo, double hi) { return {lo, hi, true, false}; }  // (lo, hi]

// A field of section struct S: parser, canonical value, schema and reference row.
template <class S>
struct Field {
  std::string key;
  std::string type;     // reference: "number", "integer", "boolean", "string", "object"
  std::string unit;     // reference: SI unit, "" for dimensionless
  std::string allowed;  // reference: range or choices
  std::string doc;
  std::function<void(S&, const json&, const std::string&)> read;
  std::function<json(const S&)> write;
  std::function<json()> schema;
  // Nested sections (objects) also render their own table.
  std::function<void(const std::string&, std::string&)> nested_reference;
};

std::string with_unit(const std::string& doc, const std::string& unit) {
  return unit.empty() ? doc : doc + " [" + unit + "]";
}

double read_number(const json& v, const std::string& ptr, const Range& r,
                   const std::string& unit) {
  if (!v.is_number()) invalid(ptr, "expected a number, got " + shown(v));
  const double x = v.get<double>();
  if (!r.contains(x)) {
    invalid(ptr, "value " + num(x) + (unit.empty() ? "" : " " + unit) +
                     " is outside the allowed range " + r.text());
  }
  return x;
}

std::int64_t read_integer(const json& v, const std::string& ptr, std::int64_t lo,
                          std::int64_t hi) {
  // A number with an integral value is an integer (1e4 too), as in JSON Schema.
  if (!v.is_number()) invalid(ptr, "expected an integer, got " + shown(v));
  const double x = v.get<double>();
  if (std::floor(x) != x) invalid(ptr, "expected an integer, got " + shown(v));
  if (x < static_cast<double>(lo) || x > static_cast<double>(hi)) {
    invalid(ptr, "value " + shown(v) + " is outside the allowed range [" + std::to_string(lo) +
                     ", " + std::to_string(hi) + "]");
  }
  return v.is_number_float() ? static_cast<std::int64_t>(x) : v.get<std::int64_t>();
}

template <class S>
Field<S> number(std::string key, double S::*m, Range r, std::string unit, std::string doc) {
  Field<S> f;
  f.key = key;
  f.type = "number";
  f.unit = unit;
  f.allowed = r.text();
  f.doc = doc;
  f.read = [=](S& s, const json& v, const std::string& p) { s.*m = read_number(v, p, r, unit); };
  f.write = [=](const S& s) { return json(static_cast<double>(s.*m)); };
  f.schema = [=] {
    json j = {{"type", "number"}, {"description", with_unit(doc, unit)}};
    r.to_schema(j);
    j["default"] = S{}.*m;
    return j;
  };
  return f;
}

template <class S>
Field<S> integer(std::string key, std::int64_t S::*m, std::int64_t lo, std::int64_t hi,
                 std::string unit, std::string doc) {
  Field<S> f;
  f.key = key;
  f.type = "integer";
  f.unit = unit;
  f.allowed = "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  f.doc = doc;
  f.read = [=](S& s, const json& v, const std::string& p) { s.*m = read_integer(v, p, lo, hi); };
  f.write = [=](const S& s) { return json(s.*m); };
  f.schema = [=] {
    return json{{"type", "integer"}, {"description", with_unit(doc, unit)},
                {"minimum", lo},     {"maximum", hi},
                {"default", S{}.*m}};
  };
  return f;
}

template <class S>
Field<S> boolean(std::string key, bool S::*m, std::string doc) {
  Field<S> f;
  f.key = key;
  f.type = "boolean";
  f.allowed = "true, false";
  f.doc = doc;
  f.read = [=](S& s, const json& v, const std::string& p) {
    if (!v.is_boolean()) invalid(p, "expected true or false, got " + shown(v));
    s.*m = v.get<bool>();
  };
  f.write = [=](const S& s) { return json(s.*m); };
  f.schema = [=] {
    return json{{"type", "boolean"}, {"description", doc}, {"default", S{}.*m}};
  };
  return f;
}

template <class S, class E>
Field<S> choice(std::string key, E S::*m, std::vector<std::pair<E, std::string>> names,
                std::string doc) {
  Field<S> f;
  f.key = key;
  f.type = "string";
  std::string list;
  for (const auto& [e, n] : names) list += (list.empty() ? "" : ", ") + ("`" + n + "`");
  f.allowed = list;
  f.doc = doc;
  f.read = [=](S& s, const json& v, const std::string& p) {
    if (v.is_string()) {
      for (const auto& [e, n] : names) {
        if (v.get<std::string>() == n) {
          s.*m = e;
          return;
        }
      }
    }
    std::string plain;
    for (const auto& [e, n] : names) plain += (plain.empty() ? "\"" : ", \"") + n + "\"";
    invalid(p, "expected one of " + plain + ", got " + shown(v));
  };
  f.write = [=](const S& s) {
    for (const auto& [e, n] : names) {
      if (s.*m == e) return json(n);
    }
    throw Error(Code::kInternal, "no name for the value of " + key);
  };
  f.schema = [=] {
    json e = json::array();
    for (const auto& [v, n] : names) e.push_back(n);
    json j = {{"type", "string"}, {"description", doc}, {"enum", e}};
    for (const auto& [v, n] : names) {
      if (S{}.*m == v) j["default"] = n;
    }
    return j;
  };
  return f;
}

template <class S>
using Table = std::vector<Field<S>>;

template <class S>
void read_table(const Table<S>& table, S& s, const json& j, const std::string& ptr) {
  if (!j.is_object()) invalid(ptr, "expected an object, got " + shown(j));
  for (const auto& [key, value] : j.items()) {
    bool known = false;
    for (const auto& f : table) known = known || f.key == key;
    if (!known) {
      std::string list;
      for (const auto& f : table) list += (list.empty() ? "" : ", ") + f.key;
      invalid(ptr + "/" + escape_token(key), "unknown key \"" + key + "\" (allowed: " + list + ")");
    }
  }
  for (const auto& f : table) {
    const std::string p = ptr + "/" + f.key;
    if (j.contains(f.key)) {
      f.read(s, j.at(f.key), p);
    } else if (f.type == "object") {
      f.read(s, json::object(), p);  // nested sections check their defaults too
    }
  }
}

template <class S>
json write_table(const Table<S>& table, const S& s) {
  json j = json::object();
  for (const auto& f : table) j[f.key] = f.write(s);
  return j;
}

template <class S>
json schema_table(const Table<S>& table, const std::string& doc) {
  json props = json::object();
  for (const auto& f : table) props[f.key] = f.schema();
  return {{"type", "object"},
          {"description", doc},
          {"additionalProperties", false},
          {"properties", props}};
}

std::string md_cell(const std::string& s) { return s.empty() ? "-" : s; }

template <class S>
void reference_table(const Table<S>& table, const std::string& path, const std::string& doc,
                     std::string& out) {
  out += "### `" + path + "`\n\n" + doc + "\n\n";
  out += "| key | type | unit | default | allowed | meaning |\n";
  out += "| --- | --- | --- | --- | --- | --- |\n";
  const S defaults{};
  for (const auto& f : table) {
    std::string def = f.type == "object" ? "see below" : f.write(defaults).dump();
    out += "| `" + f.key + "` | " + f.type + " | " + md_cell(f.unit) + " | " + def + " | " +
           md_cell(f.allowed) + " | " + f.doc + " |\n";
  }
  out += "\n";
  for (const auto& f : table) {
    if (f.nested_reference) f.nested_reference(path + "/" + f.key, out);
  }
}

template <class S, class T>
Field<S> section(std::string key, T S::*m, const Table<T>& (*table)(), std::string doc) {
  Field<S> f;
  f.key = key;
  f.type = "object";
  f.allowed = "see below";
  f.doc = doc;
  f.read = [=](S& s, const json& v, const std::string& p) {
    T t{};
    read_table(table(), t, v, p);
    s.*m = t;
  };
  f.write = [=](const S& s) { return write_table(table(), s.*m); };
  f.schema = [=] { return schema_table(table(), doc); };
  f.nested_reference = [=](const std::string& path, std::string& out) {
    reference_table(table(), path, doc, out);
  };
  return f;
}

// ---- the tables ------------------------------------------------------------------------------

const Table<GeometrySpec>& geometry_table() {
  using S = GeometrySpec;
  static const Table<S> t = {
      number("magnet_roll_diameter_m", &S::magnet_roll_diameter_m, closed(0.002, 0.5), "m",
             "Outer diameter of the magnet-roll sleeve (paper: 20 mm)."),
      number("development_roll_diameter_m", &S::development_roll_diameter_m, closed(0.002, 0.5),
             "m", "Outer diameter of the development roll (paper: 16 mm)."),
      number("gap_m", &S::gap_m, above(0, 0.01), "m",
             "Closest distance between the sleeve and the development roll, at the nip "
             "(paper: 0.3 mm). Must exceed the largest carrier diameter."),
      number("axial_length_m", &S::axial_length_m, above(0, 0.01), "m",
             "Length of the periodic slab along the roll axes (paper: 0.5 mm). Must be at "
             "least twice the dipole cutoff distance for mutual dipoles."),
      number("sector_start_deg", &S::sector_start_deg, closed(-180, 180), "deg",
             "Upstream edge of the simulated sector of the magnet roll, measured at its centre "
             "from the line of centres, positive in the sleeve's direction of motion; carriers "
             "enter here."),
      number("sector_end_deg", &S::sector_end_deg, closed(-180, 180), "deg",
             "Downstream edge of the sector; carriers leave here. The sector must hold the nip "
             "window (outputs.nip_half_angle_deg)."),
  };
  return t;
}

const Table<MotionSpec>& motion_table() {
  using S = MotionSpec;
  static const Table<S> t = {
      number("magnet_sleeve_speed_m_per_s", &S::magnet_sleeve_speed_m_per_s, above(0, 10),
             "m/s",
             "Surface speed v_s of the magnet-roll sleeve (paper: 0.24 m/s; its rpm figure "
             "disagrees, the m/s figure is taken as authoritative)."),
      number("development_roll_speed_m_per_s", &S::development_roll_speed_m_per_s,
             closed(0, 10), "m/s", "Surface speed of the development roll (paper: 0.15 m/s)."),
      boolean("counter_rotating", &S::counter_rotating,
              "true: the rolls turn in opposite senses, so both surfaces move the same way "
              "through the nip (the paper's setup); false: the development-roll surface moves "
              "against the sleeve at the nip."),
  };
  return t;
}

const Table<CarrierSpec>& carriers_table() {
  using S = CarrierSpec;
  static const Table<S> t = {
      integer("count", &S::count, 1, 10000000, "",
              "Number of carriers, constant during the run (paper: 10,000)."),
      number("diameter_m", &S::diameter_m, closed(1e-6, 1e-3), "m",
             "Carrier diameter (paper: 35 or 50 um); the median d50 when "
             "diameter_geometric_std > 1."),
      number("diameter_geometric_std", &S::diameter_geometric_std, closed(1, 3), "",
             "Geometric standard deviation sigma_g of a log-normal size distribution; 1 = all "
             "carriers of diameter_m."),
      number("diameter_truncation_sigmas", &S::diameter_truncation_sigmas, closed(0, 5), "",
             "The log-normal distribution is truncated to d50 * sigma_g^(+-this)."),
      number("density_kg_m3", &S::density_kg_m3, closed(100, 30000), "kg/m^3",
             "Carrier material density (ferrite)."),
      number("young_modulus_Pa", &S::young_modulus_Pa, above(0, 1e12), "Pa",
             "Young's modulus E, eqs (5)-(6) (paper: 0.1 GPa)."),
      number("poisson_ratio", &S::poisson_ratio, Range{0, 0.5, false, true}, "",
             "Poisson's ratio nu, eqs (5)-(6) (paper: 0.3)."),
      number("friction_coefficient", &S::friction_coefficient, closed(0, 10), "",
             "Sliding friction coefficient mu_f, eq. (4) (paper: 0.58)."),
      number("damping_ratio", &S::damping_ratio, closed(0, 10), "",
             "Normal damping as a multiple of eq. (7), eta_n = 2 sqrt(m K_n) (paper: 1)."),
      number("hamaker_J", &S::hamaker_J, closed(0, 1e-17), "J",
             "Hamaker constant A, eq. (13) (paper: 7.9e-20 J); 0 switches van der Waals off."),
      number("vdw_min_separation_m", &S::vdw_min_separation_m, above(0, 1e-8), "m",
             "Surface separation h used at and below contact in eq. (13) (paper: 0.4 nm, Born "
             "repulsion)."),
      number("vdw_cutoff_separation_m", &S::vdw_cutoff_separation_m, above(0, 1e-4), "m",
             "Surface separation beyond which the van der Waals force is neglected (at 1 um it "
             "is 1.6e-7 of its contact value)."),
      number("relative_permittivity", &S::relative_permittivity, closed(1, 1e4), "",
             "Relative permittivity eps_r of a carrier for the potential, eq. (16) (paper: 15)."),
  };
  return t;
}

const Table<SupplySpec>& supply_table() {
  using S = SupplySpec;
  static const Table<S> t = {
      number("layer_thickness_m", &S::layer_thickness_m, above(0, 0.01), "m",
             "Thickness of the developer layer on the sleeve at the upstream sector edge (as a "
             "doctor blade sets it); at least one carrier diameter."),
      number("solid_fraction", &S::solid_fraction, above(0, 0.74), "",
             "Volume fraction of carriers in the entering layer (0.74 = closest packing)."),
      boolean("recycle", &S::recycle,
              "Carriers leaving at the downstream edge re-enter at the upstream edge, so the "
              "count stays constant."),
  };
  return t;
}

const Table<ElectricSpec>& electric_table() {
  using S = ElectricSpec;
  static const Table<S> t = {
      boolean("enabled", &S::enabled,
              "Solve the electric potential around the nip (eqs 14-16); false skips it."),
      number("offset_V", &S::offset_V, closed(-1e5, 1e5), "V",
             "Bias offset of the development roll, V(t) = offset_V + amplitude_V sin(2 pi f t); "
             "the magnet sleeve is at 0 V (paper: 300 V)."),
      number("amplitude_V", &S::amplitude_V, closed(0, 1e5), "V",
             "Bias amplitude, half the peak-to-peak voltage (paper: 2000 V p-p)."),
      number("frequency_Hz", &S::frequency_Hz, closed(0, 1e9), "Hz",
             "Bias frequency f (paper: 3 or 5 kHz); 0 = constant bias offset_V."),
      number("charge_density_C_m3", &S::charge_density_C_m3, closed(-1e3, 1e3), "C/m^3",
             "Space charge density rho in eq. (16) (0: no toner charge)."),
      number("grid_spacing_m", &S::grid_spacing_m, above(0, 1e-3), "m",
             "Finite-difference grid spacing; at most a quarter of the gap."),
      number("region_half_height_m", &S::region_half_height_m, above(0, 0.1), "m",
             "The potential is solved in the rectangle |y| <= this between the sleeves (3 mm "
             "spans +-17 deg at the magnet-roll centre); below both roll radii. Beyond the "
             "sector the region holds no carriers."),
      number("region_margin_m", &S::region_margin_m, closed(0, 0.01), "m",
             "The rectangle reaches this far beyond the sleeve surfaces in x."),
      choice("mixing_rule", &S::mixing_rule,
             {{MixingRule::kMaxwellGarnett, "maxwell_garnett"},
              {MixingRule::kLichtenecker, "lichtenecker"},
              {MixingRule::kBruggeman, "bruggeman"}},
             "Effective permittivity of a grid cell partly filled by carriers, from its "
             "carrier volume fraction (electric/permittivity.h)."),
      integer("solve_every", &S::solve_every, 1, 1000000000, "steps",
              "Steps between potential solves (each warm-started from the last)."),
      number("tolerance", &S::tolerance, above(0, 0.1), "",
             "Relative residual at which the linear solve stops."),
      integer("max_iterations", &S::max_iterations, 1, 10000000, "",
              "Iteration limit of one potential solve; reaching it is a run failure."),
  };
  return t;
}

const Table<RunSpec>& run_table() {
  using S = RunSpec;
  static const Table<S> t = {
      number("duration_s", &S::duration_s, above(0, 100), "s",
             "Simulated time, warm-up included (paper: 5e6 steps of 1e-8 s = 0.05 s)."),
      number("warmup_s", &S::warmup_s, closed(0, 100), "s",
             "Time after the initial fill before statistics are taken; below duration_s."),
      number("dt_s", &S::dt_s, above(0, 1e-3), "s", "Time step (paper: 1e-8 s)."),
      integer("seed", &S::seed, 0, kMaxSafeInteger, "",
              "Random seed (initial fill, size distribution, supply); same seed and threads "
              "give bit-identical results."),
      integer("threads", &S::threads, 1, 1024, "", "Worker threads of the engine."),
      integer("monitor_every", &S::monitor_every, 1, 1000000000, "steps",
              "Steps between stability checks (finite state, overlaps, energy)."),
      number("max_overlap_ratio", &S::max_overlap_ratio, above(0, 1), "",
             "The run fails when a contact overlap exceeds this fraction of the smaller "
             "radius."),
      number("progress_interval_s", &S::progress_interval_s, above(0, 3600), "s",
             "Wall-clock time between progress reports."),
  };
  return t;
}

const Table<SnapshotFieldsSpec>& snapshot_fields_table() {
  using S = SnapshotFieldsSpec;
  static const Table<S> t = {
      boolean("velocity", &S::velocity, "Store particles/carriers/velocity [m/s]."),
      boolean("angular_velocity", &S::angular_velocity,
              "Store particles/carriers/angular_velocity [rad/s]."),
      boolean("magnetic_moment", &S::magnetic_moment,
              "Store particles/carriers/magnetic_moment [A m^2]."),
      boolean("force", &S::force, "Store particles/carriers/force [N] (total force)."),
  };
  return t;
}

const Table<FieldMapSpec>& field_map_table() {
  using S = FieldMapSpec;
  static const Table<S> t = {
      boolean("enabled", &S::enabled, "Write the magnetic field map (fields/magnetic)."),
      number("x_min_m", &S::x_min_m, closed(-1, 1), "m", "Left edge of the map."),
      number("x_max_m", &S::x_max_m, closed(-1, 1), "m", "Right edge of the map."),
      number("y_min_m", &S::y_min_m, closed(-1, 1), "m", "Lower edge of the map."),
      number("y_max_m", &S::y_max_m, closed(-1, 1), "m", "Upper edge of the map."),
      number("spacing_m", &S::spacing_m, above(0, 0.01), "m",
             "Grid spacing of the map (at most 1e7 points)."),
  };
  return t;
}

const Table<OutputSpec>& outputs_table() {
  using S = OutputSpec;
  static const Table<S> t = {
      number("snapshot_interval_s", &S::snapshot_interval_s, above(0, 100), "s",
             "Simulated time between particle snapshots; at least dt_s."),
      number("observables_interval_s", &S::observables_interval_s, above(0, 100), "s",
             "Simulated time between rows of the observables time series; at least dt_s."),
      number("checkpoint_interval_s", &S::checkpoint_interval_s, above(0, 100), "s",
             "Simulated time between checkpoints (to resume an interrupted run); at least "
             "dt_s."),
      number("nip_half_angle_deg", &S::nip_half_angle_deg, above(0, 90), "deg",
             "The nip is the region within +-this angle of the line of centres, at the "
             "magnet-roll centre (paper: 10 deg)."),
      integer("angle_bins", &S::angle_bins, 1, 100000, "",
              "Number of angular bins over the sector for the velocity and height profiles."),
      boolean("potential_snapshots", &S::potential_snapshots,
              "Store the potential at each snapshot (when electric.enabled)."),
      integer("deflate_level", &S::deflate_level, 0, 9, "",
              "gzip level of the particle datasets (0 = uncompressed)."),
      boolean("xdmf", &S::xdmf, "Write an XDMF sidecar (RESULT.xdmf) for ParaView."),
      section("snapshot_fields", &S::snapshot_fields, &snapshot_fields_table,
              "Optional per-carrier arrays at each snapshot; position and radius are always "
              "stored."),
      section("field_map", &S::field_map, &field_map_table,
              "Magnetic field map around the nip, a rectangle in the cross-section (x, y) with "
              "the magnet-roll centre at the origin and the nip on +x."),
  };
  return t;
}

// ---- magnets: parsed by magnetics/magnet_config.h; schema and reference written here ----------

json magnets_schema() {
  auto num_field = [](const std::string& doc, json extra) {
    json j = {{"type", "number"}, {"description", doc}};
    j.update(extra);
    return j;
  };
  const PoleConfig dp;
  const CounterMagnetConfig dc;
  json pole = {
      {"type", "object"},
      {"description", "One magnet-roll pole: a long block on the radial line at angle_deg."},
      {"additionalProperties", false},
      {"required", {"name", "angle_deg", "polarity"}},
      {"properties",
       {{"name", {{"type", "string"}, {"minLength", 1}, {"description", "Unique pole name."}}},
        {"angle_deg", num_field("Angle of the pole axis from the line of centres [deg].",
                                {{"minimum", -360}, {"maximum", 360}})},
        {"polarity",
         {{"type", "string"}, {"enum", {"N", "S"}}, {"description", "Pole on the outer face."}}},
        {"width_m", num_field("Width of the outer face [m].",
                              {{"exclusiveMinimum", 0}, {"default", dp.width_m}})},
        {"height_m", num_field("Radial thickness of the block, below outer_radius_m [m].",
                               {{"exclusiveMinimum", 0}, {"default", dp.height_m}})},
        {"outer_radius_m",
         num_field("Distance of the outer face from the roll centre, at most the sleeve "
                   "radius [m].",
                   {{"minimum", 0}, {"default", dp.outer_radius_m}})},
        {"remanence_T",
         num_field("Remanence B_r [T].",
                   {{"minimum", 0}, {"maximum", 2}, {"default", dp.remanence_T}})},
        {"shape",
         {{"type", "string"},
          {"enum", {"rectangle", "wedge"}},
          {"default", "wedge"},
          {"description", "Block cross-section."}}}}}};
  json counter = {
      {"type", "object"},
      {"description", "Counter magnet S0 inside the development roll."},
      {"additionalProperties", false},
      {"properties",
       {{"installed", {{"type", "boolean"}, {"default", dc.installed},
                       {"description", "false removes the counter magnet."}}},
        {"angle_deg",
         num_field("Installation angle theta_c at the development-roll centre from the line of "
                   "centres, positive downstream [deg].",
                   {{"minimum", -90}, {"maximum", 90}, {"default", dc.angle_deg}})},
        {"coercivity_ratio",
         num_field("H_c,S0 / H_c of the reference pole; the remanence scales with it.",
                   {{"minimum", 0}, {"maximum", 10}, {"default", dc.coercivity_ratio}})},
        {"reference_pole", {{"type", "string"}, {"default", dc.reference_pole},
                            {"description", "Name of the magnet-roll pole of the ratio."}}},
        {"width_m", num_field("Width of the face towards the roll surface [m].",
                              {{"exclusiveMinimum", 0}, {"default", dc.width_m}})},
        {"height_m", num_field("Radial thickness [m].",
                               {{"exclusiveMinimum", 0}, {"default", dc.height_m}})},
        {"depth_below_surface_m",
         num_field("Depth of its outer face below the development-roll surface [m].",
                   {{"minimum", 0}, {"default", dc.depth_below_surface_m}})},
        {"polarity", {{"type", "string"}, {"enum", {"N", "S"}}, {"default", "S"},
                      {"description", "Pole on the face towards the nip."}}},
        {"shape", {{"type", "string"}, {"enum", {"rectangle", "wedge"}},
                   {"default", "rectangle"}, {"description", "Block cross-section."}}}}}};
  return {{"type", "object"},
          {"description",
           "The magnets (magnetics/magnet_config.h). A given poles array replaces the seven "
           "default poles as a whole."},
          {"additionalProperties", false},
          {"properties",
           {{"magnet_roll",
             {{"type", "object"},
              {"description", "The magnet roll's poles (fixed; only the sleeve turns)."},
              {"additionalProperties", false},
              {"properties",
               {{"poles", {{"type", "array"}, {"minItems", 1}, {"items", pole}}}}}}},
            {"counter_magnet", counter}}}};
}

std::string magnets_reference() {
  std::string out =
      "### `/magnets`\n\n"
      "Parsed by `magnetics/magnet_config.h`, which states the geometry of each block; the "
      "defaults are documented assumptions (the paper's magnet design is not published).\n\n"
      "`/magnets/magnet_roll/poles`: an array of poles; a given array replaces the seven "
      "default poles as a whole. `name`, `angle_deg` and `polarity` are required in each.\n\n"
      "| key | type | unit | default | allowed | meaning |\n"
      "| --- | --- | --- | --- | --- | --- |\n"
      "| `name` | string | - | required | non-empty, unique | Pole name (N2 is the main pole). |\n"
      "| `angle_deg` | number | deg | required | [-360, 360] | Angle of the pole axis from "
      "the line of centres. |\n"
      "| `polarity` | string | - | required | `N`, `S` | Pole on the outer face. |\n"
      "| `width_m` | number | m | 0.005 | > 0 | Width of the outer face. |\n"
      "| `height_m` | number | m | 0.004 | > 0, < outer_radius_m | Radial thickness. |\n"
      "| `outer_radius_m` | number | m | 0.0088 | [0, sleeve radius] | Distance of the outer "
      "face from the roll centre. |\n"
      "| `remanence_T` | number | T | 0.3 | [0, 2] | Remanence B_r. |\n"
      "| `shape` | string | - | \"wedge\" | `rectangle`, `wedge` | Block cross-section. |\n\n"
      "Default poles: N2 0 deg (4.5 mm wide), S1 55, N1 110, S2 165, S3 215, N3 265, S4 310 "
      "deg (5 mm wide).\n\n"
      "### `/magnets/counter_magnet`\n\n"
      "| key | type | unit | default | allowed | meaning |\n"
      "| --- | --- | --- | --- | --- | --- |\n"
      "| `installed` | boolean | - | true | true, false | false removes the counter magnet. |\n"
      "| `angle_deg` | number | deg | 0.0 | [-90, 90] | Installation angle theta_c at the "
      "development-roll centre, positive downstream. |\n"
      "| `coercivity_ratio` | number | - | 0.45 | [0, 10] | H_c,S0 / H_c of the reference "
      "pole; the remanence scales with it. |\n"
      "| `reference_pole` | string | - | \"N2\" | a pole name | Pole of the ratio. |\n"
      "| `width_m` | number | m | 0.003 | > 0 | Width of the face towards the surface. |\n"
      "| `height_m` | number | m | 0.003 | > 0 | Radial thickness. |\n"
      "| `depth_below_surface_m` | number | m | 0.0006 | [0, R_dev - height_m] | Depth of "
      "its outer face below the development-roll surface. |\n"
      "| `polarity` | string | - | \"S\" | `N`, `S` | Pole facing the nip. |\n"
      "| `shape` | string | - | \"rectangle\" | `rectangle`, `wedge` | Block cross-section. |\n\n"
      "Every magnet must lie inside its roll and no two may overlap.\n\n";
  return out;
}

// ---- dipoles: parsed by magnetics/dipole_spec.h; schema and reference from this list ----------

// A field of a section parsed elsewhere: its schema keywords and reference row. The default
// comes from that parser's canonical JSON.
struct ForeignField {
  std::string key, type, unit, allowed, doc;
  json keywords;  // range / enum keywords of the schema
};

const std::vector<ForeignField>& dipole_fields() {
  static const std::vector<ForeignField> f = {
      {"method", "string", "", "`external`, `mutual`",
       "`external`: moments from the magnets' field only, eq. (12) with B = B_field; "
       "`mutual`: moments solved self-consistently with the fields of the other carriers "
       "within the cutoff, eqs (10)-(12).",
       {{"enum", {"external", "mutual"}}}},
      {"relative_permeability", "number", "", "[1, 1e12]",
       "Relative magnetic permeability mu_r of a carrier, eq. (12) (paper: 1e4); 1 switches "
       "magnetism off.",
       {{"minimum", 1}, {"maximum", 1e12}}},
      {"cutoff_diameters", "number", "", "[1, 1e6]",
       "Mutual terms for pairs closer than this many times r_i + r_j.",
       {{"minimum", 1}, {"maximum", 1e6}}},
      {"skin_diameters", "number", "", "[0, 10]",
       "Verlet skin of the dipole neighbour list, in largest diameters.",
       {{"minimum", 0}, {"maximum", 10}}},
      {"solver", "string", "", "`krylov`, `fixed_point`",
       "Moment solver for `mutual`: Krylov (conjugate gradients) on (I - beta T) m = m0, or "
       "(damped) fixed-point iteration, both warm-started.",
       {{"enum", {"krylov", "fixed_point"}}}},
      {"tolerance", "number", "", "(0, 0.5]",
       "Relative residual every solve ends below (the default keeps the solve error of the "
       "forces ~70 times below the cutoff error at 3 diameters, docs/physics.md).",
       {{"exclusiveMinimum", 0}, {"maximum", 0.5}}},
      {"inner_tolerance_ratio", "number", "", "(0, 1]",
       "A solve whose initial guess misses the tolerance iterates on to tolerance x this, so "
       "that the next solves start within tolerance (1 = stop at the tolerance).",
       {{"exclusiveMinimum", 0}, {"maximum", 1}}},
      {"max_iterations", "integer", "", "[1, 1000000]",
       "Iterations per solve (and per fallback attempt) before the run fails.",
       {{"minimum", 1}, {"maximum", 1000000}}},
      {"damping", "number", "", "(0, 1]",
       "Fixed-point relaxation factor omega (1 = plain Jacobi iteration).",
       {{"exclusiveMinimum", 0}, {"maximum", 1}}},
      {"on_divergence", "string", "", "`krylov`, `under_relax`, `error`",
       "When the fixed-point iteration diverges: switch to Krylov, under-relax, or stop with "
       "an error.",
       {{"enum", {"krylov", "under_relax", "error"}}}},
      {"update_interval_steps", "integer", "steps", "[1, 1000000000]",
       "Moments are re-solved every this many steps; forces are evaluated every step.",
       {{"minimum", 1}, {"maximum", 1000000000}}},
      {"predictor", "string", "", "`previous`, `linear`",
       "Initial guess of a solve: the last solution, or the linear extrapolation of the last "
       "two.",
       {{"enum", {"previous", "linear"}}}},
  };
  return f;
}

json dipoles_schema() {
  const json defaults = to_json(InducedDipoleOptions{});
  const std::string doc = "Induced magnetic dipoles, eqs (10)-(12) (magnetics/dipole_spec.h).";
  json props = json::object();
  for (const ForeignField& f : dipole_fields()) {
    json j = {{"type", f.type}, {"description", with_unit(f.doc, f.unit)}};
    j.update(f.keywords);
    j["default"] = defaults.at(f.key);
    props[f.key] = j;
  }
  return {{"type", "object"},
          {"description", doc},
          {"additionalProperties", false},
          {"properties", props}};
}

std::string dipoles_reference(const std::string& path) {
  const json defaults = to_json(InducedDipoleOptions{});
  std::string out = "### `" + path +
                    "`\n\nInduced magnetic dipoles, eqs (10)-(12); parsed by "
                    "`magnetics/dipole_spec.h`.\n\n"
                    "| key | type | unit | default | allowed | meaning |\n"
                    "| --- | --- | --- | --- | --- | --- |\n";
  for (const ForeignField& f : dipole_fields()) {
    out += "| `" + f.key + "` | " + f.type + " | " + md_cell(f.unit) + " | " +
           defaults.at(f.key).dump() + " | " + f.allowed + " | " + f.doc + " |\n";
  }
  return out + "\n";
}

// ---- top level ---------------------------------------------------------------------------------

const Table<JobSpec>& job_table() {
  using S = JobSpec;
  static const Table<S> t = [] {
    Table<S> t = {
        section("geometry", &S::geometry, &geometry_table,
                "The two rolls and the simulated sector. Coordinates: magnet-roll centre at "
                "the origin, development-roll centre at (R_mag + gap + R_dev, 0), z along the "
                "axes."),
        section("motion", &S::motion, &motion_table, "Sleeve surface speeds and sense."),
    };
    Field<S> magnets;
    magnets.key = "magnets";
    magnets.type = "object";
    magnets.allowed = "see below";
    magnets.doc = "The magnet roll's poles and the counter magnet.";
    magnets.read = [](S& s, const json& v, const std::string& p) {
      s.magnets = parse_magnet_config(v, s.geometry.roll_geometry(), p);
    };
    magnets.write = [](const S& s) { return to_json(s.magnets); };
    magnets.schema = [] { return magnets_schema(); };
    magnets.nested_reference = [](const std::string&, std::string& out) {
      out += magnets_reference();
    };
    t.push_back(magnets);
    t.push_back(section("carriers", &S::carriers, &carriers_table,
                        "The carrier beads and their material (eqs 3-13)."));
    t.push_back(section("supply", &S::supply, &supply_table,
                        "The developer layer entering at the upstream sector edge."));
    Field<S> dipoles;
    dipoles.key = "dipoles";
    dipoles.type = "object";
    dipoles.allowed = "see below";
    dipoles.doc = "Induced magnetic dipoles, eqs (10)-(12).";
    dipoles.read = [](S& s, const json& v, const std::string& p) {
      s.dipoles = parse_dipoles(v, p);
    };
    dipoles.write = [](const S& s) { return to_json(s.dipoles); };
    dipoles.schema = [] { return dipoles_schema(); };
    dipoles.nested_reference = [](const std::string& path, std::string& out) {
      out += dipoles_reference(path);
    };
    t.push_back(dipoles);
    t.push_back(section("electric", &S::electric, &electric_table,
                        "The electric potential between the sleeves, eqs (14)-(16)."));
    t.push_back(section("run", &S::run, &run_table, "Time stepping and execution."));
    t.push_back(section("outputs", &S::outputs, &outputs_table,
                        "What the result file holds (docs/results.md)."));
    return t;
  }();
  return t;
}

// ---- checks across fields ------------------------------------------------------------------

void check_consistency(const JobSpec& s) {
  const GeometrySpec& g = s.geometry;
  const double d_max = s.carriers.max_diameter_m();
  if (!(g.sector_start_deg < g.sector_end_deg)) {
    invalid("/geometry/sector_end_deg",
            "sector_end_deg = " + num(g.sector_end_deg) + " must be above sector_start_deg = " +
                num(g.sector_start_deg));
  }
  const double nip = s.outputs.nip_half_angle_deg;
  if (g.sector_start_deg > -nip || g.sector_end_deg < nip) {
    invalid(g.sector_start_deg > -nip ? "/geometry/sector_start_deg" : "/geometry/sector_end_deg",
            "the sector [" + num(g.sector_start_deg) + ", " + num(g.sector_end_deg) +
                "] deg must hold the nip window [-" + num(nip) + ", " + num(nip) +
                "] deg (outputs.nip_half_angle_deg)");
  }
  const ElectricSpec& e = s.electric;
  const double r_mag = 0.5 * g.magnet_roll_diameter_m, r_dev = 0.5 * g.development_roll_diameter_m;
  if (!(e.region_half_height_m < std::min(r_mag, r_dev))) {
    invalid("/electric/region_half_height_m",
            "region_half_height_m = " + num(e.region_half_height_m) +
                " m must be below the smaller roll radius " + num(std::min(r_mag, r_dev)) + " m");
  }
  if (!(g.gap_m > d_max)) {
    invalid("/geometry/gap_m", "gap_m = " + num(g.gap_m) +
                                   " m must exceed the largest carrier diameter " + num(d_max) +
                                   " m (carriers.diameter_m and its distribution)");
  }
  if (s.dipoles.method == DipoleMethod::kMutual) {
    // Pairs interact up to (cutoff + skin) x d_max; the periodic length must be twice that so
    // that no carrier meets its own image (minimum image convention).
    const double reach = s.dipoles.cutoff_diameters + s.dipoles.skin_diameters;
    const double need = 2.0 * reach * d_max;
    if (g.axial_length_m < need) {
      invalid("/geometry/axial_length_m",
              "axial_length_m = " + num(g.axial_length_m) + " m is below twice the dipole "
              "interaction range (2 x (cutoff " + num(s.dipoles.cutoff_diameters) + " + skin " +
                  num(s.dipoles.skin_diameters) + ") x " + num(d_max) + " m = " + num(need) +
                  " m), so a carrier would meet its own periodic image");
    }
  } else if (g.axial_length_m < 2.0 * d_max) {
    invalid("/geometry/axial_length_m", "axial_length_m = " + num(g.axial_length_m) +
                                            " m must be at least two carrier diameters (" +
                                            num(2.0 * d_max) + " m)");
  }
  const CarrierSpec& c = s.carriers;
  if (!(c.vdw_cutoff_separation_m > c.vdw_min_separation_m)) {
    invalid("/carriers/vdw_cutoff_separation_m",
            "vdw_cutoff_separation_m = " + num(c.vdw_cutoff_separation_m) +
                " m must exceed vdw_min_separation_m = " + num(c.vdw_min_separation_m) + " m");
  }
  if (s.supply.layer_thickness_m < d_max) {
    invalid("/supply/layer_thickness_m", "layer_thickness_m = " +
                                             num(s.supply.layer_thickness_m) +
                                             " m is thinner than the largest carrier (" +
                                             num(d_max) + " m)");
  }
  if (s.electric.grid_spacing_m > 0.25 * g.gap_m) {
    invalid("/electric/grid_spacing_m", "grid_spacing_m = " + num(s.electric.grid_spacing_m) +
                                            " m must be at most a quarter of the gap (" +
                                            num(0.25 * g.gap_m) + " m)");
  }
  const RunSpec& r = s.run;
  if (!(r.warmup_s < r.duration_s)) {
    invalid("/run/warmup_s", "warmup_s = " + num(r.warmup_s) + " s must be below duration_s = " +
                                 num(r.duration_s) + " s");
  }
  if (r.dt_s > r.duration_s) {
    invalid("/run/dt_s", "dt_s = " + num(r.dt_s) + " s is longer than duration_s = " +
                             num(r.duration_s) + " s");
  }
  if (r.duration_s / r.dt_s > 1e12) {
    invalid("/run/dt_s", "duration_s / dt_s = " + num(r.duration_s / r.dt_s) +
                             " steps is more than the limit of 1e12");
  }
  const OutputSpec& o = s.outputs;
  const std::pair<const char*, double> intervals[] = {
      {"snapshot_interval_s", o.snapshot_interval_s},
      {"observables_interval_s", o.observables_interval_s},
      {"checkpoint_interval_s", o.checkpoint_interval_s}};
  for (const auto& [key, value] : intervals) {
    if (value < r.dt_s) {
      invalid(std::string("/outputs/") + key, std::string(key) + " = " + num(value) +
                                                  " s is shorter than the time step dt_s = " +
                                                  num(r.dt_s) + " s");
    }
  }
  const FieldMapSpec& f = o.field_map;
  if (!(f.x_min_m < f.x_max_m)) {
    invalid("/outputs/field_map/x_max_m", "x_max_m = " + num(f.x_max_m) +
                                              " m must be above x_min_m = " + num(f.x_min_m));
  }
  if (!(f.y_min_m < f.y_max_m)) {
    invalid("/outputs/field_map/y_max_m", "y_max_m = " + num(f.y_max_m) +
                                              " m must be above y_min_m = " + num(f.y_min_m));
  }
  const double points =
      (std::floor((f.x_max_m - f.x_min_m) / f.spacing_m) + 1.0) *
      (std::floor((f.y_max_m - f.y_min_m) / f.spacing_m) + 1.0);
  if (points > 1e7) {
    invalid("/outputs/field_map/spacing_m", "spacing_m = " + num(f.spacing_m) + " m gives " +
                                                num(points) + " points, more than 1e7");
  }
}

}  // namespace

RollGeometry GeometrySpec::roll_geometry() const {
  RollGeometry g;
  g.magnet_roll_radius_m = 0.5 * magnet_roll_diameter_m;
  g.development_roll_radius_m = 0.5 * development_roll_diameter_m;
  g.gap_m = gap_m;
  return g;
}

double CarrierSpec::max_diameter_m() const {
  return diameter_m * std::pow(diameter_geometric_std, diameter_truncation_sigmas);
}

std::int64_t RunSpec::total_steps() const {
  return static_cast<std::int64_t>(std::llround(duration_s / dt_s));
}

JobSpec parse_job_spec(const json& spec) {
  JobSpec s;
  read_table(job_table(), s, spec, "");
  check_consistency(s);
  return s;
}

json to_json(const JobSpec& spec) { return write_table(job_table(), spec); }

json canonical_job_spec(const json& spec) { return to_json(parse_job_spec(spec)); }

json job_spec_schema() {
  json j = schema_table(job_table(),
                        "A magbrush job: one simulation of the magnetic brush in the nip of a "
                        "touchdown developing system. Every key is optional; see docs/spec.md.");
  json out = {{"$schema", "https://json-schema.org/draft/2020-12/schema"},
              {"$id", "urn:magbrush:schema:job"},
              {"title", "magbrush job spec"}};
  out.update(j);
  return out;
}

std::string job_spec_reference_markdown() {
  std::string out;
  for (const auto& f : job_table()) {
    if (f.nested_reference) f.nested_reference("/" + f.key, out);
  }
  return out;
}

}  // namespace magbrush
