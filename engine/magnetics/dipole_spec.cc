#include "magnetics/dipole_spec.h"

#include <cmath>
#include <sstream>
#include <utility>
#include <vector>

#include "core/error.h"

namespace magbrush {

namespace {

[[noreturn]] void bad(const std::string& pointer, const std::string& message) {
  throw Error(Code::kInvalidInput, message, Where{.pointer = pointer});
}

const char* const kKeys[] = {"method",        "relative_permeability", "cutoff_diameters",
                             "skin_diameters", "solver",               "tolerance",
                             "max_iterations", "damping",              "on_divergence",
                             "update_interval_steps", "predictor", "inner_tolerance_ratio"};

// Range [lo, hi], or (lo, hi] when open_lo.
double number(const nlohmann::json& j, const char* key, const std::string& pointer,
              double fallback, double lo, double hi, bool open_lo = false) {
  if (!j.contains(key)) return fallback;
  const nlohmann::json& v = j.at(key);
  const std::string where = pointer + "/" + key;
  if (!v.is_number()) bad(where, std::string(key) + " must be a number, got " + v.dump());
  const double x = v.get<double>();
  if (open_lo && !(x > lo)) {
    std::ostringstream m;
    m << key << " = " << x << " is outside the allowed range (" << lo << ", " << hi << "]";
    bad(where, m.str());
  }
  require_range(key, x, lo, hi, where);
  return x;
}

int integer(const nlohmann::json& j, const char* key, const std::string& pointer, int fallback,
            int lo, int hi) {
  if (!j.contains(key)) return fallback;
  const nlohmann::json& v = j.at(key);
  const std::string where = pointer + "/" + key;
  if (!v.is_number_integer()) {
    bad(where, std::string(key) + " must be an integer, got " + v.dump());
  }
  const auto x = v.get<long long>();
  if (x < lo || x > hi) {
    bad(where, std::string(key) + " = " + std::to_string(x) + " is outside the allowed range [" +
                   std::to_string(lo) + ", " + std::to_string(hi) + "]");
  }
  return static_cast<int>(x);
}

template <class Enum>
Enum choice(const nlohmann::json& j, const char* key, const std::string& pointer, Enum fallback,
            const std::vector<std::pair<const char*, Enum>>& names) {
  if (!j.contains(key)) return fallback;
  const nlohmann::json& v = j.at(key);
  const std::string where = pointer + "/" + key;
  std::string allowed;
  for (const auto& [name, value] : names) {
    allowed += (allowed.empty() ? "\"" : ", \"") + std::string(name) + "\"";
  }
  if (v.is_string()) {
    for (const auto& [name, value] : names) {
      if (v.get<std::string>() == name) return value;
    }
  }
  bad(where, std::string(key) + " = " + v.dump() + " must be one of " + allowed);
}

const std::vector<std::pair<const char*, DipoleMethod>> kMethods = {
    {"external", DipoleMethod::kExternal}, {"mutual", DipoleMethod::kMutual}};
const std::vector<std::pair<const char*, DipoleSolver>> kSolvers = {
    {"krylov", DipoleSolver::kKrylov}, {"fixed_point", DipoleSolver::kFixedPoint}};
const std::vector<std::pair<const char*, DivergencePolicy>> kPolicies = {
    {"krylov", DivergencePolicy::kKrylov},
    {"under_relax", DivergencePolicy::kUnderRelax},
    {"error", DivergencePolicy::kError}};

using Predictor = InducedDipoleOptions::Predictor;
const std::vector<std::pair<const char*, Predictor>> kPredictors = {
    {"previous", Predictor::kPrevious}, {"linear", Predictor::kLinear}};

template <class Enum>
const char* name_of(Enum value, const std::vector<std::pair<const char*, Enum>>& names) {
  for (const auto& [name, v] : names) {
    if (v == value) return name;
  }
  return "?";
}

}  // namespace

InducedDipoleOptions parse_dipoles(const nlohmann::json& j, const std::string& pointer) {
  if (!j.is_object()) bad(pointer, "must be a JSON object, got " + j.dump());
  for (const auto& item : j.items()) {
    bool known = false;
    for (const char* k : kKeys) known = known || item.key() == k;
    if (!known) {
      std::string list;
      for (const char* k : kKeys) list += (list.empty() ? "" : ", ") + std::string(k);
      bad(pointer + "/" + item.key(), "unknown key '" + item.key() + "' (allowed: " + list + ")");
    }
  }
  InducedDipoleOptions o;
  o.method = choice(j, "method", pointer, o.method, kMethods);
  o.relative_permeability =
      number(j, "relative_permeability", pointer, o.relative_permeability, 1.0, 1.0e12);
  o.cutoff_diameters = number(j, "cutoff_diameters", pointer, o.cutoff_diameters, 1.0, 1.0e6);
  o.skin_diameters = number(j, "skin_diameters", pointer, o.skin_diameters, 0.0, 10.0);
  o.solver = choice(j, "solver", pointer, o.solver, kSolvers);
  o.tolerance = number(j, "tolerance", pointer, o.tolerance, 0.0, 0.5, true);
  o.max_iterations = integer(j, "max_iterations", pointer, o.max_iterations, 1, 1000000);
  o.damping = number(j, "damping", pointer, o.damping, 0.0, 1.0, true);
  o.on_divergence = choice(j, "on_divergence", pointer, o.on_divergence, kPolicies);
  o.update_interval_steps =
      integer(j, "update_interval_steps", pointer, o.update_interval_steps, 1, 1000000000);
  o.inner_tolerance_ratio =
      number(j, "inner_tolerance_ratio", pointer, o.inner_tolerance_ratio, 0.0, 1.0, true);
  o.predictor = choice(j, "predictor", pointer, o.predictor, kPredictors);
  validate(o);
  return o;
}

nlohmann::json to_json(const InducedDipoleOptions& o) {
  return nlohmann::json{{"method", name_of(o.method, kMethods)},
                        {"relative_permeability", o.relative_permeability},
                        {"cutoff_diameters", o.cutoff_diameters},
                        {"skin_diameters", o.skin_diameters},
                        {"solver", name_of(o.solver, kSolvers)},
                        {"tolerance", o.tolerance},
                        {"max_iterations", o.max_iterations},
                        {"damping", o.damping},
                        {"on_divergence", name_of(o.on_divergence, kPolicies)},
                        {"update_interval_steps", o.update_interval_steps},
                        {"predictor", name_of(o.predictor, kPredictors)},
                        {"inner_tolerance_ratio", o.inner_tolerance_ratio}};
}

}  // namespace magbrush
