#include "jobs/sweep.h"

#include <cmath>
#include <cstdio>
#include <limits>
#include <set>

#include "jobs/json_input.h"

namespace magbrush {
namespace {

using nlohmann::json;

[[noreturn]] void fail(const std::string& pointer, const std::string& message) {
  throw Error(Code::kInvalidInput, message, Where{-1, -1, "", pointer});
}

void reject_unknown_keys(const json& object, const std::set<std::string>& allowed,
                         const std::string& pointer) {
  for (auto it = object.begin(); it != object.end(); ++it) {
    if (!allowed.count(it.key())) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      fail((json::json_pointer(pointer) / it.key()).to_string(),
           "unknown field \"" + it.key() + "\" (allowed: " + list + ")");
    }
  }
}

const char* type_name(const json& v) { return v.type_name(); }

std::string require_string(const json& object, const char* key, const std::string& pointer) {
  const json& v = object.at(key);
  if (!v.is_string()) {
    fail(pointer + "/" + key, std::string("must be a string, got ") + type_name(v));
  }
  return v.get<std::string>();
}

double require_number(const json& object, const char* key, const std::string& pointer) {
  if (!object.contains(key)) fail(pointer, std::string("missing field \"") + key + "\"");
  const json& v = object.at(key);
  if (!v.is_number())
    fail(pointer + "/" + key, std::string("must be a number, got ") + type_name(v));
  const double d = v.get<double>();
  if (!std::isfinite(d)) fail(pointer + "/" + key, "must be finite");
  return d;
}

// Rounds to 15 significant digits (see sweep.h: ranges give the numbers a user would type).
double round15(double v) {
  char text[40];
  std::snprintf(text, sizeof text, "%.15g", v);
  return std::strtod(text, nullptr);
}

std::vector<json> expand_range(const json& range, const std::string& pointer,
                               std::size_t max_jobs) {
  if (!range.is_object()) {
    fail(pointer, std::string("must be an object {start, stop, step}, got ") + type_name(range));
  }
  reject_unknown_keys(range, {"start", "stop", "step"}, pointer);
  const double start = require_number(range, "start", pointer);
  const double stop = require_number(range, "stop", pointer);
  const double step = require_number(range, "step", pointer);
  if (step == 0.0) fail(pointer + "/step", "must not be 0");
  const double span = (stop - start) / step;
  if (span < -1e-9) {
    fail(pointer + "/step", "step " + json(step).dump() + " moves away from stop " +
                                json(stop).dump() + " (start " + json(start).dump() +
                                "): give the step the sign of stop - start");
  }
  // Inclusive stop with a tolerance of 1e-9 of a step for floating error (sweep.h).
  const double count_d = std::floor(span + 1e-9) + 1.0;
  if (!(count_d <= double(max_jobs))) {
    throw SweepTooLarge("range has " + json(count_d).dump() + " values, more than the " +
                            std::to_string(max_jobs) + " jobs a sweep may have",
                        pointer);
  }
  const auto count = static_cast<std::size_t>(count_d);
  const bool integral = range["start"].is_number_integer() && range["stop"].is_number_integer() &&
                        range["step"].is_number_integer();
  std::vector<json> values;
  values.reserve(count);
  for (std::size_t k = 0; k < count; ++k) {
    if (integral) {
      values.emplace_back(range["start"].get<std::int64_t>() +
                          std::int64_t(k) * range["step"].get<std::int64_t>());
      continue;
    }
    double v = start + double(k) * step;
    if (std::abs(v - stop) <= 1e-9 * std::abs(step)) v = stop;
    values.emplace_back(round15(v));
  }
  return values;
}

// Multiplies with saturation at SIZE_MAX.
std::size_t saturating_mul(std::size_t a, std::size_t b) {
  if (a != 0 && b > std::numeric_limits<std::size_t>::max() / a) {
    return std::numeric_limits<std::size_t>::max();
  }
  return a * b;
}

bool is_prefix_pointer(const std::string& prefix, const std::string& pointer) {
  return pointer == prefix ||
         (pointer.size() > prefix.size() && pointer.compare(0, prefix.size(), prefix) == 0 &&
          pointer[prefix.size()] == '/');
}

}  // namespace

SweepSpec parse_sweep_spec(const json& spec, std::size_t max_jobs) {
  if (!spec.is_object())
    fail("", std::string("a sweep spec must be an object, got ") + type_name(spec));
  reject_unknown_keys(spec, {"$schema", "name", "description", "base", "mode", "axes", "study"},
                      "");
  SweepSpec sweep;
  if (spec.contains("study")) sweep.study = spec["study"];
  if (spec.contains("$schema")) require_string(spec, "$schema", "");
  if (spec.contains("name")) sweep.name = require_string(spec, "name", "");
  if (spec.contains("description")) sweep.description = require_string(spec, "description", "");
  if (!spec.contains("base")) fail("", "missing field \"base\" (the job spec the axes vary)");
  if (!spec["base"].is_object()) {
    fail("/base", std::string("must be an object (a job spec), got ") + type_name(spec["base"]));
  }
  sweep.base = spec["base"];
  if (spec.contains("mode")) {
    const std::string mode = require_string(spec, "mode", "");
    if (mode == "grid") {
      sweep.mode = SweepMode::kGrid;
    } else if (mode == "zip") {
      sweep.mode = SweepMode::kZip;
    } else {
      fail("/mode", "must be \"grid\" or \"zip\", got \"" + mode + "\"");
    }
  }
  if (!spec.contains("axes"))
    fail("", "missing field \"axes\" (a list of {pointer, values|range})");
  const json& axes = spec["axes"];
  if (!axes.is_array()) fail("/axes", std::string("must be an array, got ") + type_name(axes));
  if (axes.empty())
    fail("/axes", "must have at least one axis (submit a job without axes to /jobs)");
  for (std::size_t i = 0; i < axes.size(); ++i) {
    const std::string where = "/axes/" + std::to_string(i);
    const json& a = axes[i];
    if (!a.is_object())
      fail(where, std::string("must be an object {pointer, values|range}, got ") + type_name(a));
    reject_unknown_keys(a, {"pointer", "values", "range"}, where);
    if (!a.contains("pointer"))
      fail(where, "missing field \"pointer\" (a JSON pointer into the job spec)");
    SweepAxis axis;
    axis.pointer = require_string(a, "pointer", where);
    if (axis.pointer.empty() || axis.pointer[0] != '/') {
      fail(where + "/pointer",
           "\"" + axis.pointer +
               "\" is not a JSON pointer into the job spec (it must start with /)");
    }
    try {
      json::json_pointer check(axis.pointer);
    } catch (const json::exception& e) {
      fail(where + "/pointer", "\"" + axis.pointer + "\" is not a valid JSON pointer: " + e.what());
    }
    for (const auto& other : sweep.axes) {
      if (is_prefix_pointer(other.pointer, axis.pointer) ||
          is_prefix_pointer(axis.pointer, other.pointer)) {
        fail(where + "/pointer", "\"" + axis.pointer + "\" overlaps the axis \"" + other.pointer +
                                     "\" (each field may be swept by one axis only)");
      }
    }
    const bool has_values = a.contains("values");
    const bool has_range = a.contains("range");
    if (has_values == has_range) fail(where, "needs exactly one of \"values\" and \"range\"");
    if (has_values) {
      const json& values = a["values"];
      if (!values.is_array())
        fail(where + "/values", std::string("must be an array, got ") + type_name(values));
      if (values.empty()) fail(where + "/values", "must not be empty");
      if (values.size() > max_jobs) {
        throw SweepTooLarge("axis has " + std::to_string(values.size()) +
                                " values, more than the " + std::to_string(max_jobs) +
                                " jobs a sweep may have",
                            where + "/values");
      }
      axis.values.assign(values.begin(), values.end());
    } else {
      axis.values = expand_range(a["range"], where + "/range", max_jobs);
      axis.from_range = true;
    }
    sweep.axes.push_back(std::move(axis));
  }
  if (sweep.mode == SweepMode::kZip) {
    for (std::size_t i = 1; i < sweep.axes.size(); ++i) {
      if (sweep.axes[i].values.size() != sweep.axes[0].values.size()) {
        fail("/axes/" + std::to_string(i), "a zip sweep needs axes of equal length: axis 0 has " +
                                               std::to_string(sweep.axes[0].values.size()) +
                                               " values, axis " + std::to_string(i) + " has " +
                                               std::to_string(sweep.axes[i].values.size()));
      }
    }
  }
  const std::size_t size = sweep_size(sweep);
  if (size > max_jobs) {
    throw SweepTooLarge(
        "sweep has " +
            (size == std::numeric_limits<std::size_t>::max() ? std::string("too many")
                                                             : std::to_string(size)) +
            " jobs, more than the maximum of " + std::to_string(max_jobs),
        "/axes");
  }
  return sweep;
}

std::size_t sweep_size(const SweepSpec& sweep) {
  if (sweep.axes.empty()) return 1;
  if (sweep.mode == SweepMode::kZip) return sweep.axes[0].values.size();
  std::size_t n = 1;
  for (const auto& a : sweep.axes) n = saturating_mul(n, a.values.size());
  return n;
}

std::vector<SweepJob> expand_sweep(const SweepSpec& sweep, const JobValidator& validate) {
  json base;
  try {
    base = validate(sweep.base);
  } catch (const Error& e) {
    throw Error(e.code(), "base job spec: " + e.message(),
                Where{-1, -1, "", "/base" + e.where().pointer});
  }
  const std::size_t n = sweep_size(sweep);
  std::vector<SweepJob> jobs;
  jobs.reserve(n);
  std::vector<std::size_t> index(sweep.axes.size(), 0);
  for (std::size_t j = 0; j < n; ++j) {
    // Value index of every axis for job j (grid: mixed radix, last axis fastest).
    if (sweep.mode == SweepMode::kZip) {
      std::fill(index.begin(), index.end(), j);
    } else {
      std::size_t rest = j;
      for (std::size_t i = sweep.axes.size(); i-- > 0;) {
        index[i] = rest % sweep.axes[i].values.size();
        rest /= sweep.axes[i].values.size();
      }
    }
    SweepJob job;
    job.spec = base;
    job.params = json::object();
    std::string described;
    for (std::size_t i = 0; i < sweep.axes.size(); ++i) {
      const auto& axis = sweep.axes[i];
      const json& value = axis.values[index[i]];
      try {
        job.spec[json::json_pointer(axis.pointer)] = value;
      } catch (const json::exception& e) {
        fail("/axes/" + std::to_string(i) + "/pointer",
             "\"" + axis.pointer + "\" does not name a field of the job spec: " + e.what());
      }
      job.params[axis.pointer] = value;
      described += (described.empty() ? "" : ", ") + axis.pointer + " = " + dump_json(value);
    }
    try {
      job.spec = validate(job.spec);
    } catch (const Error& e) {
      std::string pointer = "/base" + e.where().pointer;
      for (std::size_t i = 0; i < sweep.axes.size(); ++i) {
        if (is_prefix_pointer(sweep.axes[i].pointer, e.where().pointer)) {
          pointer = "/axes/" + std::to_string(i) +
                    (sweep.axes[i].from_range ? std::string("/range")
                                              : "/values/" + std::to_string(index[i]));
          break;
        }
      }
      throw Error(e.code(),
                  "sweep job " + std::to_string(j) + " (" + described + "): " + e.message(),
                  Where{-1, -1, "", pointer});
    }
    jobs.push_back(std::move(job));
  }
  return jobs;
}

}  // namespace magbrush
