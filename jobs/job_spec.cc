// Job spec parsing. Each section of the spec is a table of fields, described once: the table
// gives the parser, the defaults, the ranges, the canonical JSON, the JSON Schema and the
// Markdown reference, so they cannot disagree. Fields are numbers, integers, booleans, strings,
// enums (choice), nested sections and arrays of objects (list); a field may carry a check
// across fields, run once it is read. The engine's own checks of how the magnets fit together
// (magnetics/magnet_config.h) are mapped to the pointer of the field they blame; the checks
// across sections (check_consistency) are code.
#include "jobs/job_spec.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <type_traits>
#include <utility>

#include "core/error.h"
#include "core/number_text.h"
#include "jobs/fidelity.h"
#include "jobs/json_input.h"

namespace magbrush {
namespace {

using nlohmann::json;

constexpr double kInf = std::numeric_limits<double>::infinity();
// Largest integer a JSON number keeps exactly in every implementation (IEEE double).
constexpr std::int64_t kMaxSafeInteger = (std::int64_t{1} << 53) - 1;

std::string num(double v) { return number_text(v, 10); }

// A JSON value for messages, shortened.
std::string shown(const json& v) {
  std::string s = dump_json(v);
  if (s.size() > 60) s = printable(s, 57);  // cut at a character, not inside one
  return s;
}

[[noreturn]] void invalid(const std::string& pointer, const std::string& message) {
  throw Error(Code::kInvalidInput, message, Where{.pointer = pointer});
}

// A field's value is refused: the message names the key (the pointer's last token).
[[noreturn]] void refuse(const std::string& pointer, const std::string& message) {
  invalid(pointer, pointer.substr(pointer.rfind('/') + 1) + " " + message);
}

// An interval of allowed values; open ends are exclusive (an infinite end is always open).
struct Range {
  double lo = -kInf;
  double hi = kInf;
  bool lo_open = false;
  bool hi_open = false;

  bool contains(double v) const {
    return (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
  }
  std::string text() const {
    const bool lo_x = lo_open || std::isinf(lo), hi_x = hi_open || std::isinf(hi);
    return std::string(lo_x ? "(" : "[") + num(lo) + ", " + num(hi) + (hi_x ? ")" : "]");
  }
  void to_schema(json& j) const {
    if (std::isfinite(lo)) j[lo_open ? "exclusiveMinimum" : "minimum"] = lo;
    if (std::isfinite(hi)) j[hi_open ? "exclusiveMaximum" : "maximum"] = hi;
  }
};
Range closed(double lo, double hi) { return {lo, hi, false, false}; }
Range above(double lo, double hi) { return {lo, hi, true, false}; }  // (lo, hi]
Range at_least(double lo) { return {lo, kInf, false, false}; }       // [lo, inf)
Range positive() { return {0, kInf, true, false}; }                  // (0, inf)

// When spec_hash_form() leaves a field out, given its value and its section's.
using HashOmits = std::function<bool(const json& value, const json& section)>;

// A field of an object S: parser, canonical value, schema and reference row.
template <class S>
struct Field {
  std::string key;
  std::string type;     // reference: "number", "integer", "boolean", "string", "object", "array"
  std::string unit;     // reference: SI unit, "" for dimensionless
  std::string allowed;  // reference: range or choices
  std::string doc;
  bool required = false;  // must be given (array items); has no default
  std::function<void(S&, const json&, const std::string&)> read;
  std::function<json(const S&)> write;
  // The field's schema; `defaults` is the object S that holds the defaults.
  std::function<json(const S& defaults)> schema;
  // Sections and arrays of objects also render their own table, below their parent's.
  std::function<void(const std::string&, const S& defaults, std::string&)> nested_reference;
  // A check across fields, run once this field is read (given or not): sees the object S,
  // whose earlier fields are read, and this field's pointer.
  std::function<void(const S&, const std::string&)> check;
  // A field added after results were first cached: left out of the spec hash while it holds
  // its default, so that the cache keys of earlier results stay (spec_hash_form()). Fields of
  // sections only (not of array items).
  bool hash_omits_default = false;
  // Or left out where this says so, given its value and its section's (a default changed after
  // results were cached: the hash leaves out the old default's value, not the new one).
  HashOmits hash_omits;
  // Sections: collect the pointers of such fields below them, with when each is left out.
  std::function<void(const std::string&, const S& defaults,
                     std::vector<std::pair<std::string, HashOmits>>&)>
      nested_hash_omitted;
};

template <class S>
using Table = std::vector<Field<S>>;

template <class S>
Field<S> required(Field<S> f) {
  f.required = true;
  return f;
}

// Marks a field added after results were first cached (see Field::hash_omits_default).
template <class S>
Field<S> added_after_cache(Field<S> f) {
  f.hash_omits_default = true;
  return f;
}

// Marks a field whose place in the spec hash spec_hash_form() decides by `omits`.
template <class S>
Field<S> omitted_from_hash_where(Field<S> f, HashOmits omits) {
  f.hash_omits = std::move(omits);
  return f;
}

template <class S>
Field<S> checked(Field<S> f,
                 std::type_identity_t<std::function<void(const S&, const std::string&)>> check) {
  f.check = std::move(check);
  return f;
}

std::string with_unit(const std::string& doc, const std::string& unit) {
  return unit.empty() ? doc : doc + " [" + unit + "]";
}

double read_number(const json& v, const std::string& ptr, const Range& r, const std::string& unit) {
  if (!v.is_number()) refuse(ptr, "must be a number, got " + shown(v));
  const double x = v.get<double>();
  if (!r.contains(x)) {
    refuse(ptr, "= " + num(x) + (unit.empty() ? "" : " " + unit) +
                    " is outside the allowed range " + r.text());
  }
  return x;
}

std::int64_t read_integer(const json& v, const std::string& ptr, std::int64_t lo, std::int64_t hi) {
  // A number with an integral value is an integer (1e4 too), as in JSON Schema.
  if (!v.is_number()) refuse(ptr, "must be an integer, got " + shown(v));
  const double x = v.get<double>();
  if (std::floor(x) != x) refuse(ptr, "must be an integer, got " + shown(v));
  if (x < static_cast<double>(lo) || x > static_cast<double>(hi)) {
    refuse(ptr, "= " + shown(v) + " is outside the allowed range [" + std::to_string(lo) + ", " +
                    std::to_string(hi) + "]");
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
  f.schema = [=](const S& d) {
    json j = {{"type", "number"}, {"description", with_unit(doc, unit)}};
    r.to_schema(j);
    j["default"] = d.*m;
    return j;
  };
  return f;
}

// I: the member's integer type (std::int64_t, int).
template <class S, class I>
Field<S> integer(std::string key, I S::*m, std::int64_t lo, std::int64_t hi, std::string unit,
                 std::string doc) {
  Field<S> f;
  f.key = key;
  f.type = "integer";
  f.unit = unit;
  f.allowed = "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  f.doc = doc;
  f.read = [=](S& s, const json& v, const std::string& p) {
    s.*m = static_cast<I>(read_integer(v, p, lo, hi));
  };
  f.write = [=](const S& s) { return json(s.*m); };
  f.schema = [=](const S& d) {
    return json{{"type", "integer"},
                {"description", with_unit(doc, unit)},
                {"minimum", lo},
                {"maximum", hi},
                {"default", d.*m}};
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
    if (!v.is_boolean()) refuse(p, "must be true or false, got " + shown(v));
    s.*m = v.get<bool>();
  };
  f.write = [=](const S& s) { return json(s.*m); };
  f.schema = [=](const S& d) {
    return json{{"type", "boolean"}, {"description", doc}, {"default", d.*m}};
  };
  return f;
}

// A string; min_length 1 refuses "". `allowed` is the reference's description of the values.
template <class S>
Field<S> text(std::string key, std::string S::*m, std::size_t min_length, std::string allowed,
              std::string doc) {
  Field<S> f;
  f.key = key;
  f.type = "string";
  f.allowed = allowed;
  f.doc = doc;
  f.read = [=](S& s, const json& v, const std::string& p) {
    if (!v.is_string()) refuse(p, "must be a string, got " + shown(v));
    if (v.get_ref<const std::string&>().size() < min_length) {
      refuse(p, "must be a string of at least " + std::to_string(min_length) +
                    " character(s), got " + shown(v));
    }
    s.*m = v.get<std::string>();
  };
  f.write = [=](const S& s) { return json(s.*m); };
  f.schema = [=](const S& d) {
    json j = {{"type", "string"}, {"description", doc}};
    if (min_length > 0) j["minLength"] = min_length;
    j["default"] = d.*m;
    return j;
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
    refuse(p, "must be one of " + plain + ", got " + shown(v));
  };
  f.write = [=](const S& s) {
    for (const auto& [e, n] : names) {
      if (s.*m == e) return json(n);
    }
    throw Error(Code::kInternal, "no name for the value of " + key);
  };
  f.schema = [=](const S& d) {
    json e = json::array();
    for (const auto& [v, n] : names) e.push_back(n);
    json j = {{"type", "string"}, {"description", doc}, {"enum", e}};
    for (const auto& [v, n] : names) {
      if (d.*m == v) j["default"] = n;
    }
    return j;
  };
  return f;
}

// An array of distinct strings, each accepted by `known` (else refused with the allowed
// `names`), stored sorted so that the same set gives the same canonical form. min_items 1
// refuses [].
template <class S>
Field<S> string_set(std::string key, std::vector<std::string> S::*m, std::size_t min_items,
                    std::function<const std::vector<std::string>&()> names, std::string doc) {
  Field<S> f;
  f.key = key;
  f.type = "array";
  f.allowed = "distinct strings of the list below";
  f.doc = doc;
  f.read = [=](S& s, const json& v, const std::string& p) {
    if (!v.is_array()) refuse(p, "must be an array of strings, got " + shown(v));
    if (v.size() < min_items) {
      refuse(p, "must hold at least " + std::to_string(min_items) + " name(s), got " + shown(v));
    }
    std::vector<std::string> out;
    for (std::size_t i = 0; i < v.size(); ++i) {
      const std::string item_ptr = p + "/" + std::to_string(i);
      const json& e = v[i];
      const std::vector<std::string>& allowed = names();
      if (!e.is_string() ||
          std::find(allowed.begin(), allowed.end(), e.get<std::string>()) == allowed.end()) {
        std::string list;
        for (const auto& n : allowed) list += (list.empty() ? "" : ", ") + n;
        invalid(item_ptr, key + "[" + std::to_string(i) + "] = " + shown(e) +
                              " is not one of the allowed names (" + list + ")");
      }
      if (std::find(out.begin(), out.end(), e.get<std::string>()) != out.end()) {
        invalid(item_ptr, key + "[" + std::to_string(i) + "] = " + shown(e) + " is listed twice");
      }
      out.push_back(e.get<std::string>());
    }
    std::sort(out.begin(), out.end());
    s.*m = out;
  };
  f.write = [=](const S& s) { return json(s.*m); };
  f.schema = [=](const S& d) {
    json items = {{"type", "string"}, {"enum", names()}};
    json j = {{"type", "array"},     {"description", doc},    {"items", items},
              {"uniqueItems", true}, {"minItems", min_items}, {"default", d.*m}};
    return j;
  };
  return f;
}

// Reads object `j` into `s`, which holds the defaults: unknown keys and missing required keys
// are refused; every field is read (sections also when absent, to run their checks).
template <class S>
void read_table(const Table<S>& table, S& s, const json& j, const std::string& ptr) {
  if (!j.is_object()) invalid(ptr, "expected an object, got " + shown(j));
  for (const auto& [key, value] : j.items()) {
    bool known = false;
    for (const auto& f : table) known = known || f.key == key;
    if (!known) {
      std::string list;
      for (const auto& f : table) list += (list.empty() ? "" : ", ") + f.key;
      invalid((json::json_pointer(ptr) / key).to_string(),
              "unknown key \"" + key + "\" (allowed: " + list + ")");
    }
  }
  for (const auto& f : table) {
    if (f.required && !j.contains(f.key)) {
      invalid(ptr + "/" + f.key, "the required key \"" + f.key + "\" is missing");
    }
  }
  for (const auto& f : table) {
    const std::string p = ptr + "/" + f.key;
    if (j.contains(f.key)) {
      f.read(s, j.at(f.key), p);
    } else if (f.type == "object") {
      f.read(s, json::object(), p);  // nested sections check their defaults too
    }
    if (f.check) f.check(s, p);
  }
}

template <class S>
json write_table(const Table<S>& table, const S& s) {
  json j = json::object();
  for (const auto& f : table) j[f.key] = f.write(s);
  return j;
}

template <class S>
json schema_table(const Table<S>& table, const std::string& doc, const S& defaults) {
  json props = json::object(), req = json::array();
  for (const auto& f : table) {
    props[f.key] = f.schema(defaults);
    if (f.required) {
      props[f.key].erase("default");
      req.push_back(f.key);
    }
  }
  json j = {{"type", "object"},
            {"description", doc},
            {"additionalProperties", false},
            {"properties", props}};
  if (!req.empty()) j["required"] = req;
  return j;
}

std::string md_cell(const std::string& s) { return s.empty() ? "-" : s; }

template <class S>
void reference_table(const Table<S>& table, const std::string& path, const std::string& doc,
                     const S& defaults, std::string& out) {
  out += "### `" + path + "`\n\n" + doc + "\n\n";
  out += "| key | type | unit | default | allowed | meaning |\n";
  out += "| --- | --- | --- | --- | --- | --- |\n";
  for (const auto& f : table) {
    const std::string def = f.required                                ? "required"
                            : f.type == "object" || f.type == "array" ? "see below"
                                                                      : f.write(defaults).dump();
    out += "| `" + f.key + "` | " + f.type + " | " + md_cell(f.unit) + " | " + def + " | " +
           md_cell(f.allowed) + " | " + f.doc + " |\n";
  }
  out += "\n";
  for (const auto& f : table) {
    if (f.nested_reference) f.nested_reference(path + "/" + f.key, defaults, out);
  }
}

// The pointers below `path` of the fields marked added_after_cache, with their defaults.
template <class S>
void hash_omitted_fields(const Table<S>& table, const std::string& path, const S& defaults,
                         std::vector<std::pair<std::string, HashOmits>>& out) {
  for (const auto& f : table) {
    if (f.hash_omits_default) {
      out.emplace_back(path + "/" + f.key,
                       [d = f.write(defaults)](const json& v, const json&) { return v == d; });
    }
    if (f.hash_omits) out.emplace_back(path + "/" + f.key, f.hash_omits);
    if (f.nested_hash_omitted) f.nested_hash_omitted(path + "/" + f.key, defaults, out);
  }
}

// A nested object: member m of S, read into (so its defaults are those of S's defaults).
template <class S, class T>
Field<S> section(std::string key, T S::*m, const Table<T>& (*table)(), std::string doc) {
  Field<S> f;
  f.key = key;
  f.type = "object";
  f.allowed = "see below";
  f.doc = doc;
  f.read = [=](S& s, const json& v, const std::string& p) { read_table(table(), s.*m, v, p); };
  f.write = [=](const S& s) { return write_table(table(), s.*m); };
  f.schema = [=](const S& d) { return schema_table(table(), doc, d.*m); };
  f.nested_reference = [=](const std::string& path, const S& d, std::string& out) {
    reference_table(table(), path, doc, d.*m, out);
  };
  f.nested_hash_omitted = [=](const std::string& path, const S& d,
                              std::vector<std::pair<std::string, HashOmits>>& out) {
    hash_omitted_fields(table(), path, d.*m, out);
  };
  return f;
}

// An array of at least min_items objects T, each read from T{}'s defaults; a given array
// replaces the default one as a whole. item_doc describes one item.
template <class S, class T>
Field<S> list(std::string key, std::vector<T> S::*m, const Table<T>& (*table)(),
              std::size_t min_items, std::string doc, std::string item_doc) {
  Field<S> f;
  f.key = key;
  f.type = "array";
  f.allowed = std::to_string(min_items) + " or more objects";
  f.doc = doc;
  f.read = [=](S& s, const json& v, const std::string& p) {
    if (!v.is_array() || v.size() < min_items) {
      refuse(p, "must be an array of at least " + std::to_string(min_items) + " object(s), got " +
                    shown(v));
    }
    std::vector<T> items(v.size());
    for (std::size_t i = 0; i < v.size(); ++i) {
      read_table(table(), items[i], v[i], p + "/" + std::to_string(i));
    }
    s.*m = std::move(items);
  };
  const auto write = [=](const S& s) {
    json a = json::array();
    for (const T& t : s.*m) a.push_back(write_table(table(), t));
    return a;
  };
  f.write = write;
  f.schema = [=](const S& d) {
    return json{{"type", "array"},
                {"description", doc},
                {"minItems", min_items},
                {"items", schema_table(table(), item_doc, T{})},
                {"default", write(d)}};
  };
  f.nested_reference = [=](const std::string& path, const S& d, std::string& out) {
    reference_table(table(), path, doc + " Each item: " + item_doc, T{}, out);
    out += "Default `" + path + "`:\n\n|";
    for (const auto& g : table()) out += " " + g.key + " |";
    out += "\n|";
    for (std::size_t i = 0; i < table().size(); ++i) out += " --- |";
    out += "\n";
    for (const T& t : d.*m) {
      out += "|";
      for (const auto& g : table()) out += " " + g.write(t).dump() + " |";
      out += "\n";
    }
    out += "\n";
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
      number("magnet_sleeve_speed_m_per_s", &S::magnet_sleeve_speed_m_per_s, above(0, 10), "m/s",
             "Surface speed v_s of the magnet-roll sleeve (paper: 0.24 m/s; its rpm figure "
             "disagrees, the m/s figure is taken as authoritative)."),
      number("development_roll_speed_m_per_s", &S::development_roll_speed_m_per_s, closed(0, 10),
             "m/s", "Surface speed of the development roll (paper: 0.15 m/s)."),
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

// The field's schema with a "pattern" (a check the parser also makes, in a checked()).
template <class S>
Field<S> with_pattern(Field<S> f, std::string pattern) {
  f.schema = [schema = f.schema, pattern](const S& d) {
    json j = schema(d);
    j["pattern"] = pattern;
    return j;
  };
  return f;
}

bool is_spec_hash(const std::string& s) {
  return s.size() == 64 && s.find_first_not_of("0123456789abcdef") == std::string::npos;
}

const Table<InitialStateSpec>& initial_state_table() {
  using S = InitialStateSpec;
  static const Table<S> t = {
      checked(
          with_pattern(
              text("settle_spec_hash", &S::settle_spec_hash, 0, "\"\" or 64 lower-case hex digits",
                   "Spec hash (jobs/spec_hash.h) of the job whose final checkpoint this run "
                   "starts from (that job sets /outputs/final_checkpoint); \"\": the initial "
                   "fill. The clock starts at the state's time, so warmup_s and duration_s "
                   "still count from the original start. The service runs such a job after "
                   "that job succeeded; `magbrush run` needs the state file (--initial-state)."),
              "^([0-9a-f]{64})?$"),
          [](const S& s, const std::string& p) {
            if (!s.settle_spec_hash.empty() && !is_spec_hash(s.settle_spec_hash)) {
              invalid(p, "settle_spec_hash = \"" + printable(s.settle_spec_hash, 80) +
                             "\" is not a spec hash (64 lower-case hex digits) or \"\"");
            }
          }),
      checked(number("perturbation_relative", &S::perturbation_relative, closed(0, 0.1), "",
                     "Each velocity component of the initial state is multiplied by (1 + this "
                     "x u), u uniform in [-1, 1] from /run/seed, so that seeds part."),
              [](const S& s, const std::string& p) {
                if (s.perturbation_relative > 0 && s.settle_spec_hash.empty()) {
                  invalid(p, "perturbation_relative = " + num(s.perturbation_relative) +
                                 " perturbs an initial state, but settle_spec_hash is \"\" "
                                 "(the run starts from the initial fill)");
                }
              }),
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
      added_after_cache(choice(
          "stability_check", &S::stability_check,
          {{StabilityCheck::kRefuse, "refuse"}, {StabilityCheck::kMonitor, "monitor"}},
          "A dt_s above the engine's critical-step estimate (eqs 5-8, docs/engine.md): "
          "`refuse` stops before the run with both numbers; `monitor` (an explicit override) "
          "runs, records the refusal as a warning with the estimate in the result "
          "(parameters/engine, summary `stability_warning`) and relies on the run-time "
          "stability monitor to stop the run when it goes unstable (docs/accuracy.md).")),
      added_after_cache(choice(
          "tangential_damping", &S::tangential_damping,
          {{TangentialDamping::kExplicit, "explicit"}, {TangentialDamping::kImplicit, "implicit"}},
          "How the tangential contact dashpot of eq. (4) is integrated: `explicit` (with the "
          "half-step velocity, as every other force; the paper's scheme and the default) or "
          "`implicit` (trapezoidal in the contact's own motion: on the small nip scene within "
          "noise of the reference at 1e-7 s, where `explicit` is 7 % low in shear; its "
          "tangential limit is the undamped one, so the critical-step estimate becomes the "
          "normal mode's, which is not conservative: docs/physics.md, \"Contacts\").")),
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
      added_after_cache(section("initial_state", &S::initial_state, &initial_state_table,
                                "Start from another job's final checkpoint (a settled scene) "
                                "instead of the initial fill.")),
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
      added_after_cache(boolean("final_checkpoint", &S::final_checkpoint,
                                "Write a checkpoint of the last state into the result: a settled "
                                "state that other jobs start from (/run/initial_state).")),
      section("snapshot_fields", &S::snapshot_fields, &snapshot_fields_table,
              "Optional per-carrier arrays at each snapshot; position and radius are always "
              "stored."),
      section("field_map", &S::field_map, &field_map_table,
              "Magnetic field map around the nip, a rectangle in the cross-section (x, y) with "
              "the magnet-roll centre at the origin and the nip on +x."),
  };
  return t;
}

// ---- magnets (magnetics/magnet_config.h states the geometry of each block) ---------------------

const std::vector<std::pair<Polarity, std::string>> kPolarities = {{Polarity::kNorth, "N"},
                                                                   {Polarity::kSouth, "S"}};
const std::vector<std::pair<BlockShape, std::string>> kShapes = {
    {BlockShape::kRectangle, "rectangle"}, {BlockShape::kWedge, "wedge"}};

const Table<PoleConfig>& pole_table() {
  using S = PoleConfig;
  static const Table<S> t = {
      required(text("name", &S::name, 1, "non-empty, unique",
                    "Pole name, unique in the roll (N2 is the main pole).")),
      required(number("angle_deg", &S::angle_deg, closed(-360, 360), "deg",
                      "Angle of the pole axis from the line of centres, at the magnet-roll "
                      "centre.")),
      required(choice("polarity", &S::polarity, kPolarities,
                      "Pole on the outer face (`N`: magnetised outwards).")),
      number("width_m", &S::width_m, positive(), "m", "Width of the outer face."),
      number("height_m", &S::height_m, positive(), "m",
             "Radial thickness of the block; below outer_radius_m."),
      number("outer_radius_m", &S::outer_radius_m, at_least(0), "m",
             "Distance of the outer face from the roll centre; at most the sleeve radius."),
      number("remanence_T", &S::remanence_T, closed(0, kMaxRemanence_T), "T", "Remanence B_r."),
      choice("shape", &S::shape, kShapes,
             "Block cross-section: `rectangle` (side faces parallel to the axis) or `wedge` "
             "(side faces on the radial lines through the outer-face corners)."),
  };
  return t;
}

const Table<MagnetRollConfig>& magnet_roll_table() {
  using S = MagnetRollConfig;
  static const Table<S> t = {
      list("poles", &S::poles, &pole_table, 1,
           "The poles of the magnet roll; a given array replaces the default poles as a whole.",
           "a long block on the radial line at angle_deg, magnetised along it."),
  };
  return t;
}

const Table<CounterMagnetConfig>& counter_magnet_table() {
  using S = CounterMagnetConfig;
  static const Table<S> t = {
      boolean("installed", &S::installed, "false removes the counter magnet."),
      number("angle_deg", &S::angle_deg, closed(-90, 90), "deg",
             "Installation angle theta_c at the development-roll centre from the line of "
             "centres, positive downstream."),
      number("coercivity_ratio", &S::coercivity_ratio, closed(0, 10), "",
             "H_c,S0 / H_c of the reference pole; the remanence scales with it (at most "
             "2 T)."),
      text("reference_pole", &S::reference_pole, 0, "a pole name",
           "Name of the magnet-roll pole of the ratio."),
      number("width_m", &S::width_m, positive(), "m", "Width of the face towards the surface."),
      number("height_m", &S::height_m, positive(), "m", "Radial thickness."),
      number("depth_below_surface_m", &S::depth_below_surface_m, at_least(0), "m",
             "Depth of its outer face below the development-roll surface; at most the "
             "development-roll radius minus height_m."),
      choice("polarity", &S::polarity, kPolarities, "Pole on the face towards the nip."),
      choice("shape", &S::shape, kShapes, "Block cross-section (as for the poles)."),
  };
  return t;
}

const Table<MagnetConfig>& magnets_table() {
  using S = MagnetConfig;
  static const Table<S> t = {
      section("magnet_roll", &S::magnet_roll, &magnet_roll_table,
              "The magnet roll's poles (fixed; only the sleeve turns)."),
      section("counter_magnet", &S::counter_magnet, &counter_magnet_table,
              "Counter magnet S0 inside the development roll."),
  };
  return t;
}

// The engine's checks of how the magnets fit together in `geometry`, at the blamed field.
void check_magnets(const MagnetConfig& magnets, const RollGeometry& geometry,
                   const std::string& ptr) {
  try {
    validate_magnet_config(magnets, geometry);
  } catch (const MagnetConfigError& e) {
    const MagnetFault& f = e.fault();
    std::string p = ptr;
    switch (f.part) {
      case MagnetFault::Part::kPoles:
        p += "/magnet_roll/poles";
        break;
      case MagnetFault::Part::kPole:
        p += "/magnet_roll/poles/" + std::to_string(f.pole);
        break;
      case MagnetFault::Part::kCounterMagnet:
        p += "/counter_magnet";
        break;
    }
    invalid(f.member.empty() ? p : p + "/" + f.member, e.message());
  }
}

// ---- dipoles (magnetics/induced_dipole.h) ----------------------------------------------------

const Table<InducedDipoleOptions>& dipoles_table() {
  using S = InducedDipoleOptions;
  static const Table<S> t = {
      choice("method", &S::method,
             {{DipoleMethod::kExternal, "external"}, {DipoleMethod::kMutual, "mutual"}},
             "`external`: moments from the magnets' field only, eq. (12) with B = B_field; "
             "`mutual`: moments solved self-consistently with the fields of the other carriers "
             "within the cutoff, eqs (10)-(12)."),
      number("relative_permeability", &S::relative_permeability, closed(1, 1e12), "",
             "Relative magnetic permeability mu_r of a carrier, eq. (12) (paper: 1e4); 1 "
             "switches magnetism off."),
      number("cutoff_diameters", &S::cutoff_diameters, closed(1, 1e6), "",
             "Mutual terms for pairs closer than this many times r_i + r_j."),
      number("skin_diameters", &S::skin_diameters, closed(0, 10), "",
             "Verlet skin of the dipole neighbour list, in largest diameters."),
      choice("solver", &S::solver,
             {{DipoleSolver::kKrylov, "krylov"}, {DipoleSolver::kFixedPoint, "fixed_point"}},
             "Moment solver for `mutual`: Krylov (conjugate gradients) on (I - beta T) m = m0, "
             "or (damped) fixed-point iteration, both warm-started."),
      number("tolerance", &S::tolerance, above(0, 0.5), "",
             "Relative residual every solve ends below (the default keeps the solve error of "
             "the forces ~70 times below the cutoff error at 3 diameters, docs/physics.md)."),
      number("inner_tolerance_ratio", &S::inner_tolerance_ratio, above(0, 1), "",
             "A solve whose initial guess misses the tolerance iterates on to tolerance x this, "
             "so that the next solves start within tolerance (1 = stop at the tolerance)."),
      integer("max_iterations", &S::max_iterations, 1, 1000000, "",
              "Iterations per solve (and per fallback attempt) before the run fails."),
      number("damping", &S::damping, above(0, 1), "",
             "Fixed-point relaxation factor omega (1 = plain Jacobi iteration)."),
      choice("on_divergence", &S::on_divergence,
             {{DivergencePolicy::kKrylov, "krylov"},
              {DivergencePolicy::kUnderRelax, "under_relax"},
              {DivergencePolicy::kError, "error"}},
             "When the fixed-point iteration diverges: switch to Krylov, under-relax, or stop "
             "with an error."),
      integer("update_interval_steps", &S::update_interval_steps, 1, 1000000000, "steps",
              "Moments are re-solved every this many steps; forces are evaluated every step "
              "(every force_interval_steps steps if that is above 1)."),
      added_after_cache(
          integer("far_update_factor", &S::far_update_factor, 1, 1000000, "",
                  "1: off. Else the moments of the carriers outside the nip window plus "
                  "far_margin_deg are re-solved only every this many x update_interval_steps "
                  "steps, and their dipole forces among themselves held in between "
                  "(docs/engine.md, \"Far from the nip\"); the near carriers see the far "
                  "ones' held moments.")),
      added_after_cache(number("far_margin_deg", &S::far_margin_deg, closed(0, 180), "deg",
                               "far_update_factor: carriers within "
                               "/outputs/nip_half_angle_deg plus this of the line of centres "
                               "count as near.")),
      added_after_cache(integer(
          "force_interval_steps", &S::force_interval_steps, 1, 100, "steps",
          "The field sample and the whole dipole force of eq. (9) per carrier (external, "
          "mutual and far parts) computed every this many steps (and at every moment solve, "
          "list rebuild, reorder, recycle and resume) and held in between; the moments are "
          "then re-solved every max(update_interval_steps, this) steps (docs/engine.md, "
          "\"Held dipole forces\"). 1: every step.")),
      added_after_cache(integer(
          "far_field_interval_steps", &S::far_field_interval_steps, 0, 1000000000, "steps",
          "0: off (the pairs beyond cutoff_diameters are left out). Else every this many steps "
          "the field of the carriers and axial images beyond the cutoff is recomputed from the "
          "moments and relaxed into a map over the cross-section held in the lab frame, which "
          "the moments and forces then see like the magnets' field (docs/accuracy.md, "
          "\"Against every pair\"; mutual dipoles only).")),
      added_after_cache(number("far_field_cell_diameters", &S::far_field_cell_diameters,
                               closed(0.5, 100), "",
                               "far_field_interval_steps: the map's cells across the "
                               "cross-section, in carrier diameters.")),
      added_after_cache(number("far_field_relaxation", &S::far_field_relaxation, above(0, 1), "",
                               "far_field_interval_steps: each update moves the map this "
                               "fraction of the way to the new far field.")),
      // Its default was "map" until the map's gradient was found to miss most of the far force;
      // the cache keys of the results from then hold no far_field_mode, so the hash leaves out
      // "map" (and the mode wherever the far field is off), not the default.
      omitted_from_hash_where(
          choice("far_field_mode", &S::far_field_mode,
                 {{InducedDipoleOptions::FarFieldMode::kMap, "map"},
                  {InducedDipoleOptions::FarFieldMode::kCarriers, "carriers"}},
                 "far_field_interval_steps: where the far field and its gradient (the far force) "
                 "are held between updates: each carrier's own from the update (carriers; the "
                 "map's for a carrier that has moved more than a cell since), or the lab-frame "
                 "map's cells (map). Against every pair the map's gradient misses 40-80 % of the "
                 "far force, each carrier's own 1-2 % (docs/accuracy.md)."),
          [](const json& v, const json& dipoles) {
            const auto interval = dipoles.find("far_field_interval_steps");
            return v == "map" || interval == dipoles.end() || *interval == 0;
          }),
      choice("predictor", &S::predictor,
             {{InducedDipoleOptions::Predictor::kPrevious, "previous"},
              {InducedDipoleOptions::Predictor::kLinear, "linear"}},
             "Initial guess of a solve: the last solution, or the linear extrapolation of the "
             "last two."),
  };
  return t;
}

// ---- fidelity (jobs/fidelity.h) ---------------------------------------------------------------

const Table<FidelitySpec>& fidelity_table() {
  using S = FidelitySpec;
  static const Table<S> t = {
      choice("mode", &S::mode, {{FidelityMode::kManual, "manual"}, {FidelityMode::kAuto, "auto"}},
             "`manual`: the method fields as the spec writes them (or their defaults); `auto`: "
             "the rule of docs/accuracy.md (\"Automatic fidelity\") picks the method fields "
             "the spec does not set itself (the list of /fidelity/given: the time step and "
             "dashpot, the dipole method, cutoff, intervals and far field, the Poisson "
             "settings); those it sets are kept (\"given\")."),
      number("tolerance_percent", &S::tolerance_percent, above(0, 100), "%",
             "Auto: the asked metrics stay within this many percent of the reference (dt "
             "1e-8 s, moments every step at a wide cutoff with the far field, Poisson at every "
             "observables row)."),
      string_set("metrics", &S::metrics, 1, &fidelity_metric_names,
                 "Auto: the summary metrics the run is for (base names of the summary's "
                 "<name>_mean keys, or the electric field_* keys); none electric: no Poisson "
                 "solve. Default: the nip count, the contacts and the shear per contact (drag and "
                 "torque must be asked for)."),
      string_set("given", &S::given, 0, &fidelity_method_fields,
                 "Auto: the method fields the spec sets itself, kept as given (JSON pointers); "
                 "absent: the method fields present in the spec. Must be empty in manual mode."),
  };
  return t;
}

// ---- top level ---------------------------------------------------------------------------------

const Table<JobSpec>& job_table() {
  using S = JobSpec;
  static const Table<S> t = {
      section("geometry", &S::geometry, &geometry_table,
              "The two rolls and the simulated sector. Coordinates: magnet-roll centre at "
              "the origin, development-roll centre at (R_mag + gap + R_dev, 0), z along the "
              "axes."),
      section("motion", &S::motion, &motion_table, "Sleeve surface speeds and sense."),
      checked(section("magnets", &S::magnets, &magnets_table,
                      "The magnet roll's poles and the counter magnet (the geometry of each "
                      "block: magnetics/magnet_config.h; the defaults are documented "
                      "assumptions, the paper's magnet design is not published). Every magnet "
                      "must lie inside its roll and no two may overlap."),
              [](const S& s, const std::string& p) {
                check_magnets(s.magnets, s.geometry.roll_geometry(), p);
              }),
      section("carriers", &S::carriers, &carriers_table,
              "The carrier beads and their material (eqs 3-13)."),
      section("supply", &S::supply, &supply_table,
              "The developer layer entering at the upstream sector edge."),
      section("dipoles", &S::dipoles, &dipoles_table, "Induced magnetic dipoles, eqs (10)-(12)."),
      section("electric", &S::electric, &electric_table,
              "The electric potential between the sleeves, eqs (14)-(16)."),
      section("run", &S::run, &run_table, "Time stepping and execution."),
      section("outputs", &S::outputs, &outputs_table,
              "What the result file holds (docs/results.md)."),
      added_after_cache(section("fidelity", &S::fidelity, &fidelity_table,
                                "Who picks the method settings: the spec (manual) or the rule "
                                "of automatic fidelity (docs/accuracy.md).")),
  };
  return t;
}

// ---- checks across fields ------------------------------------------------------------------

void check_consistency(const JobSpec& s) {
  const GeometrySpec& g = s.geometry;
  const double d_max = s.carriers.max_diameter_m();
  if (!(g.sector_start_deg < g.sector_end_deg)) {
    invalid("/geometry/sector_end_deg",
            "sector_end_deg = " + num(g.sector_end_deg) +
                " must be above sector_start_deg = " + num(g.sector_start_deg));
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
              "axial_length_m = " + num(g.axial_length_m) +
                  " m is below twice the dipole "
                  "interaction range (2 x (cutoff " +
                  num(s.dipoles.cutoff_diameters) + " + skin " + num(s.dipoles.skin_diameters) +
                  ") x " + num(d_max) + " m = " + num(need) +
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
    invalid("/supply/layer_thickness_m", "layer_thickness_m = " + num(s.supply.layer_thickness_m) +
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
    invalid("/run/warmup_s", "warmup_s = " + num(r.warmup_s) +
                                 " s must be below duration_s = " + num(r.duration_s) + " s");
  }
  if (!(std::isfinite(r.dt_s) && r.dt_s > 0)) {  // a step the automatic fidelity chose
    invalid("/run/dt_s", "dt_s = " + num(r.dt_s) + " s is not a positive finite time step");
  }
  if (r.dt_s > r.duration_s) {
    invalid("/run/dt_s",
            "dt_s = " + num(r.dt_s) + " s is longer than duration_s = " + num(r.duration_s) + " s");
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
      invalid(std::string("/outputs/") + key,
              std::string(key) + " = " + num(value) +
                  " s is shorter than the time step dt_s = " + num(r.dt_s) + " s");
    }
  }
  const FieldMapSpec& f = o.field_map;
  if (!(f.x_min_m < f.x_max_m)) {
    invalid("/outputs/field_map/x_max_m",
            "x_max_m = " + num(f.x_max_m) + " m must be above x_min_m = " + num(f.x_min_m));
  }
  if (!(f.y_min_m < f.y_max_m)) {
    invalid("/outputs/field_map/y_max_m",
            "y_max_m = " + num(f.y_max_m) + " m must be above y_min_m = " + num(f.y_min_m));
  }
  const double points = (std::floor((f.x_max_m - f.x_min_m) / f.spacing_m) + 1.0) *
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
  if (s.fidelity.mode == FidelityMode::kAuto) {
    const bool listed = spec.contains("fidelity") && spec["fidelity"].contains("given");
    if (!listed) {
      // The method fields the spec sets itself (fidelity_method_fields is sorted).
      s.fidelity.given.clear();
      for (const std::string& pointer : fidelity_method_fields()) {
        if (spec.contains(json::json_pointer(pointer))) s.fidelity.given.push_back(pointer);
      }
    }
    s = resolve_fidelity(s, nullptr);
  } else if (!s.fidelity.given.empty()) {
    invalid("/fidelity/given",
            "given lists method fields kept by automatic fidelity; it must be "
            "empty when /fidelity/mode is \"manual\"");
  }
  check_consistency(s);
  return s;
}

json to_json(const JobSpec& spec) { return write_table(job_table(), spec); }

json to_json(const MagnetConfig& magnets) { return write_table(magnets_table(), magnets); }

json canonical_job_spec(const json& spec) { return to_json(parse_job_spec(spec)); }

json spec_hash_form(const json& canonical_spec) {
  static const std::vector<std::pair<std::string, HashOmits>> omitted = [] {
    std::vector<std::pair<std::string, HashOmits>> out;
    hash_omitted_fields(job_table(), "", JobSpec{}, out);
    return out;
  }();
  // Each field's test sees its section as the canonical spec has it (before any is left out).
  json out = canonical_spec;
  for (const auto& [pointer, omits] : omitted) {
    const json::json_pointer p(pointer);
    if (!canonical_spec.contains(p)) continue;
    if (omits(canonical_spec.at(p), canonical_spec.at(p.parent_pointer()))) {
      out.at(p.parent_pointer()).erase(p.back());
    }
  }
  return out;
}

json job_spec_schema() {
  json j = schema_table(job_table(),
                        "A magbrush job: one simulation of the magnetic brush in the nip of a "
                        "touchdown developing system. Every key is optional; see docs/spec.md.",
                        JobSpec{});
  json out = {{"$schema", "https://json-schema.org/draft/2020-12/schema"},
              {"$id", "urn:magbrush:schema:job"},
              {"title", "magbrush job spec"}};
  out.update(j);
  return out;
}

std::string job_spec_reference_markdown() {
  std::string out;
  const JobSpec defaults;
  for (const auto& f : job_table()) {
    if (f.nested_reference) f.nested_reference("/" + f.key, defaults, out);
  }
  return out;
}

}  // namespace magbrush
