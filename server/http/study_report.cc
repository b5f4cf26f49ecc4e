#include "server/http/study_report.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include "core/error.h"
#include "core/number_text.h"
#include "jobs/job_spec.h"
#include "render/scatter_chart.h"

namespace magbrush {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The sample series behind a metric, or nullptr for the field fluctuation (no series).
const std::vector<double>* series_of(const StudyRunResult& r, const std::string& metric) {
  const NipStatistics& s = r.statistics;
  if (metric == "carriers_in_nip") return &s.carriers_in_nip;
  if (metric == "shear_per_contact_uN") return &s.shear_per_contact_uN;
  if (metric == "development_roll_contacts") return &s.development_roll_contacts;
  if (metric == "development_roll_torque_N_m") return &s.development_roll_torque_N_m;
  if (metric == "development_roll_drag_per_contact_uN") {
    return &s.development_roll_drag_per_contact_uN;
  }
  if (metric == "brush_speed_ratio_nip") return &s.speed_ratio_nip;
  if (metric == "brush_speed_ratio_upstream") return &s.speed_ratio_upstream;
  return nullptr;
}

// The summary's key of an aggregated metric.
std::string summary_key(const std::string& metric) {
  if (metric == "field_fluctuation_relative_std") return metric;
  return metric + "_mean";
}

double mean_of(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x;
  return v.empty() ? kNaN : s / static_cast<double>(v.size());
}

double std_of(const std::vector<double>& v) {
  if (v.size() < 2) return 0.0;
  const double m = mean_of(v);
  double ss = 0.0;
  for (double x : v) ss += (x - m) * (x - m);
  return std::sqrt(ss / (static_cast<double>(v.size()) - 1.0));
}

// One run's mean and standard error of a metric; present = false when it has none.
MetricValue run_value(const StudyRunResult& r, const MetricNoise& noise) {
  MetricValue v;
  if (!r.ok) return v;
  if (noise.series) {
    const std::vector<double>& x = *series_of(r, noise.metric);
    if (x.empty()) return v;
    v.mean = mean_of(x);
    v.stderr_of_mean = block_plateau(block_curve(x)).stderr_of_mean;
  } else {
    const std::string key = summary_key(noise.metric);
    if (!r.summary.contains(key)) return v;
    v.mean = r.summary[key].get<double>();
    v.stderr_of_mean = noise.run_stderr;
  }
  v.present = std::isfinite(v.mean);
  return v;
}

// The mean over an entry's seeds and its standard error (study_report.h).
MetricValue entry_value(const StudyEntry& e, const MetricNoise& noise) {
  std::vector<double> means;
  double se2 = 0.0;
  for (const StudyRunResult& r : e.seeds) {
    const MetricValue v = run_value(r, noise);
    if (!v.present) return MetricValue{};
    means.push_back(v.mean);
    se2 += v.stderr_of_mean * v.stderr_of_mean;
  }
  MetricValue out;
  if (means.empty()) return out;
  const double k = static_cast<double>(means.size());
  out.mean = mean_of(means);
  out.stderr_of_mean = std::max(std::sqrt(se2) / k, std_of(means) / std::sqrt(k));
  out.present = true;
  return out;
}

void measure_noise(StudyResults& res) {
  res.noise.clear();
  for (const std::string& m : study_metric_names()) {
    MetricNoise n;
    n.metric = m;
    n.series = series_of(StudyRunResult{}, m) != nullptr;
    bool present = true;
    double se2 = 0.0;
    for (const StudyRunResult& r : res.reference.seeds) {
      if (n.series) {
        const std::vector<double>& x = *series_of(r, m);
        n.curves.push_back(block_curve(x));
        n.plateaus.push_back(block_plateau(n.curves.back()));
        n.seed_means.push_back(mean_of(x));
        se2 += n.plateaus.back().stderr_of_mean * n.plateaus.back().stderr_of_mean;
        present = present && !x.empty();
      } else {
        const std::string key = summary_key(m);
        present = present && r.summary.contains(key);
        if (present) n.seed_means.push_back(r.summary[key].get<double>());
      }
    }
    if (!present) continue;
    n.seed_std = std_of(n.seed_means);
    n.rms_plateau_se = std::sqrt(se2 / static_cast<double>(res.reference.seeds.size()));
    n.run_stderr = n.series ? n.rms_plateau_se : n.seed_std;
    res.noise.push_back(std::move(n));
  }
}

void cost_of(StudyEntry& e) {
  double wall = 0.0, per_ms = 0.0, ps = 0.0;
  for (const StudyRunResult& r : e.seeds) {
    wall += r.wall_s;
    if (r.ok) {
      per_ms += 1e-3 / (r.summary["steps_per_s"].get<double>() * r.dt_s);
    } else {
      per_ms += r.simulated_s > 0 ? r.wall_s / (1e3 * r.simulated_s) : kNaN;
    }
    if (r.ok) {
      ps += r.summary["steps_per_s"].get<double>() * r.summary["carriers"].get<double>();
    }
    e.threads = r.threads;
    if (!r.ok && !e.failure) {
      e.ok = false;
      e.failure = &r;
    }
  }
  const double k = static_cast<double>(e.seeds.size());
  e.wall_s = wall;
  e.wall_s_per_simulated_ms = per_ms / k;
  e.particle_steps_per_s = e.ok ? ps / k : kNaN;
}

void compare(StudyEntry& e, const StudyResults& res) {
  const StudySpec& s = *res.study;
  e.max_deviation_percent = 0.0;
  e.max_resolution_percent = 0.0;
  for (const MetricNoise& n : res.noise) {
    MetricValue v = entry_value(e, n);
    const MetricValue& ref = res.reference.metrics.at(n.metric);
    if (v.present && ref.present) {
      const double scale = std::abs(ref.mean);
      const double se = std::hypot(v.stderr_of_mean, ref.stderr_of_mean);
      v.deviation_percent = scale > 0 ? 100.0 * (v.mean - ref.mean) / scale : kNaN;
      v.deviation_se = combined_deviation(v.mean, v.stderr_of_mean, ref.mean, ref.stderr_of_mean);
      v.within_noise = v.deviation_se < s.within_noise;
      v.resolution_percent = scale > 0 ? 100.0 * s.within_noise * se / scale : kNaN;
      if (std::find(s.metrics.begin(), s.metrics.end(), n.metric) != s.metrics.end() &&
          std::isfinite(v.deviation_percent)) {
        e.max_deviation_percent = std::max(e.max_deviation_percent, std::abs(v.deviation_percent));
        e.max_resolution_percent = std::max(e.max_resolution_percent, v.resolution_percent);
      }
    }
    e.metrics[n.metric] = v;
  }
}

bool acceptable(const StudyEntry& e, const StudySpec& s) {
  if (!e.ok) return false;
  for (const std::string& m : s.metrics) {
    auto it = e.metrics.find(m);
    if (it == e.metrics.end() || !it->second.present) continue;
    const MetricValue& v = it->second;
    if (!v.within_noise && !(std::abs(v.deviation_percent) <= s.tolerance_percent)) return false;
  }
  return true;
}

std::string num(double v, int digits = 4) {
  if (!std::isfinite(v)) return std::isnan(v) ? "" : (v > 0 ? "inf" : "-inf");
  return number_text(v, digits);
}

std::string csv_cell(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::vector<const StudyEntry*> rows_of(const StudyResults& res) {
  std::vector<const StudyEntry*> rows{&res.reference};
  for (const auto& e : res.convergence) rows.push_back(&e);
  for (const auto& e : res.variants) rows.push_back(&e);
  return rows;
}

std::string outcome_text(const StudyEntry& e) {
  if (e.ok) return "ok";
  const StudyRunResult& f = *e.failure;
  return "failed: " + f.error_code + (f.error_check.empty() ? "" : " in " + f.error_check) +
         (f.error_step >= 0 ? " at step " + std::to_string(f.error_step) : "");
}

}  // namespace

void analyse(StudyResults& res) {
  const StudySpec& s = *res.study;
  measure_noise(res);
  res.observables_interval_s =
      canonical_job_spec(s.base)["outputs"]["observables_interval_s"].get<double>();
  cost_of(res.reference);
  for (const MetricNoise& n : res.noise) {
    MetricValue v = entry_value(res.reference, n);
    if (!n.series) v.stderr_of_mean = n.seed_std / std::sqrt(double(res.reference.seeds.size()));
    res.reference.metrics[n.metric] = v;
  }
  for (auto* list : {&res.convergence, &res.variants}) {
    for (StudyEntry& e : *list) {
      cost_of(e);
      compare(e, res);
    }
  }
  // The noise line: the median over the study's metrics of a one-seed comparison's resolution.
  std::vector<double> resolutions;
  for (const MetricNoise& n : res.noise) {
    if (std::find(s.metrics.begin(), s.metrics.end(), n.metric) == s.metrics.end()) continue;
    const MetricValue& ref = res.reference.metrics.at(n.metric);
    if (!ref.present || ref.mean == 0.0) continue;
    resolutions.push_back(100.0 * s.within_noise * std::hypot(n.run_stderr, ref.stderr_of_mean) /
                          std::abs(ref.mean));
  }
  std::sort(resolutions.begin(), resolutions.end());
  res.noise_line_percent = resolutions.empty() ? 0.0 : resolutions[resolutions.size() / 2];

  // The front: ok variants and the reference (error 0), cheapest first.
  std::vector<StudyEntry*> pts{&res.reference};
  for (StudyEntry& e : res.variants) {
    if (e.ok) pts.push_back(&e);
  }
  std::stable_sort(pts.begin(), pts.end(), [](const StudyEntry* a, const StudyEntry* b) {
    return a->wall_s_per_simulated_ms < b->wall_s_per_simulated_ms;
  });
  double best = std::numeric_limits<double>::infinity();
  for (StudyEntry* e : pts) {
    if (e->max_deviation_percent < best) {
      e->on_front = true;
      best = e->max_deviation_percent;
    }
  }
  res.recommended = nullptr;
  for (const StudyEntry* e : pts) {
    if (e != &res.reference && acceptable(*e, s)) {
      res.recommended = e;
      break;
    }
  }
  std::ostringstream why;
  if (res.recommended) {
    const StudyEntry& r = *res.recommended;
    why << "**" << r.run->name << "** (" << method_text(r.run->changes)
        << "): the cheapest run whose every compared metric is within noise (< "
        << num(s.within_noise) << " combined standard errors) or within "
        << num(s.tolerance_percent) << " % of the reference; largest deviation "
        << num(r.max_deviation_percent, 3) << " % (resolution " << num(r.max_resolution_percent, 3)
        << " %), " << num(r.wall_s_per_simulated_ms, 3) << " wall s per simulated ms against "
        << num(res.reference.wall_s_per_simulated_ms, 3) << " for the reference ("
        << num(res.reference.wall_s_per_simulated_ms / r.wall_s_per_simulated_ms, 3)
        << " x faster).";
  } else {
    why << "No variant stays within noise or within " << num(s.tolerance_percent)
        << " % of the reference on every compared metric: keep the reference's settings.";
  }
  res.recommendation = why.str();
}

std::string study_csv_text(const StudyResults& res) {
  std::ostringstream out;
  out << "name,kind,changes,seeds,outcome,failed_code,failed_check,failed_step,failed_message,"
         "threads,dt_s,wall_s,wall_s_per_simulated_ms,particle_steps_per_s,"
         "max_abs_deviation_percent,resolution_percent,on_front,recommended";
  for (const std::string& m : study_metric_names()) {
    out << "," << m << "_mean," << m << "_stderr," << m << "_deviation_percent," << m
        << "_deviation_se," << m << "_within_noise";
  }
  out << "\n";
  for (const StudyEntry* e : rows_of(res)) {
    const StudyRunResult* f = e->failure;
    out << csv_cell(e->run->name) << "," << e->run->kind << ","
        << csv_cell(e == &res.reference ? "" : method_text(e->run->changes)) << ","
        << e->seeds.size() << "," << (e->ok ? "ok" : "failed") << "," << (f ? f->error_code : "")
        << "," << csv_cell(f ? f->error_check : "") << ","
        << (f && f->error_step >= 0 ? std::to_string(f->error_step) : "") << ","
        << csv_cell(f ? f->error_message : "") << "," << e->threads << ","
        << num(e->seeds.front().dt_s, 6) << "," << num(e->wall_s, 4) << ","
        << num(e->wall_s_per_simulated_ms, 4) << "," << num(e->particle_steps_per_s, 4) << ","
        << (e->ok ? num(e->max_deviation_percent, 6) : "") << ","
        << (e->ok && e != &res.reference ? num(e->max_resolution_percent, 6) : "") << ","
        << (e->on_front ? "yes" : "no") << "," << (e == res.recommended ? "yes" : "no");
    for (const std::string& m : study_metric_names()) {
      auto it = e->metrics.find(m);
      if (it == e->metrics.end() || !it->second.present) {
        out << ",,,,,";
        continue;
      }
      const MetricValue& v = it->second;
      const bool ref = e == &res.reference;
      out << "," << num(v.mean, 8) << "," << num(v.stderr_of_mean, 6) << ","
          << (ref ? "" : num(v.deviation_percent, 6)) << "," << (ref ? "" : num(v.deviation_se, 6))
          << "," << (ref ? "" : (v.within_noise ? "yes" : "no"));
    }
    out << "\n";
  }
  return out.str();
}

std::string noise_csv_text(const StudyResults& res) {
  std::ostringstream out;
  out << "metric,seed,block_samples,block_length_s,blocks,stderr,stderr_uncertainty,plateau\n";
  for (const MetricNoise& n : res.noise) {
    if (!n.series) continue;
    for (std::size_t k = 0; k < n.curves.size(); ++k) {
      for (std::size_t p = 0; p < n.curves[k].size(); ++p) {
        const BlockPoint& b = n.curves[k][p];
        out << n.metric << "," << res.reference.seeds[k].seed << "," << b.block_samples << ","
            << num(static_cast<double>(b.block_samples) * res.observables_interval_s, 6) << ","
            << b.blocks << "," << num(b.stderr_of_mean, 6) << "," << num(b.uncertainty, 6) << ","
            << (n.plateaus[k].index == p ? (n.plateaus[k].reached ? "yes" : "last (no plateau)")
                                         : "")
            << "\n";
      }
    }
  }
  return out.str();
}

void write_study_chart(const StudyResults& res, const std::string& path) {
  const StudySpec& s = *res.study;
  ScatterChart c;
  c.title = "Method study: error against cost (" + std::to_string(res.reference.threads) +
            " thread" + (res.reference.threads == 1 ? "" : "s") + ")";
  c.x_label = "cost: wall seconds per simulated millisecond";
  c.y_label = "largest |deviation| from the reference over the metrics (%)";
  const double floor = std::max(1e-3, 0.1 * res.noise_line_percent);
  std::vector<std::pair<double, double>> front;
  auto add = [&](const StudyEntry& e, Marker marker, Rgba colour) {
    ChartPoint p;
    p.x = e.wall_s_per_simulated_ms;
    p.label = e.run->name;
    p.marker = marker;
    p.colour = colour;
    if (!e.ok) {
      p.on_top_edge = true;
      p.marker = Marker::kCross;
      p.colour = {0.8, 0.1, 0.1, 1};
      p.label += " (failed)";
    } else if (&e == &res.reference) {
      p.on_bottom_edge = true;  // its error is 0 by definition
      p.label += " (error 0)";
      if (e.on_front) front.emplace_back(p.x, 0.0);
    } else {
      p.y = std::max(floor, e.max_deviation_percent);
      if (e.on_front) front.emplace_back(p.x, p.y);
    }
    if (std::isfinite(p.x) && p.x > 0) c.points.push_back(p);
  };
  add(res.reference, Marker::kDiamond, {0.1, 0.55, 0.2, 1});
  for (const StudyEntry& e : res.convergence) add(e, Marker::kCircle, {0.45, 0.45, 0.45, 1});
  for (const StudyEntry& e : res.variants) {
    add(e, e.on_front ? Marker::kDisc : Marker::kCircle, {0.1, 0.3, 0.7, 1});
  }
  std::sort(front.begin(), front.end());
  c.line = front;
  c.line_label = "Pareto front";
  if (res.noise_line_percent > 0) {
    c.y_reference = res.noise_line_percent;
    c.y_reference_label = "noise: " + num(s.within_noise, 2) + " combined SE (median over metrics)";
  }
  c.edge_label = "failed (the engine stopped the run)";
  render_scatter_chart(c, path);
}

std::string study_report_text(const StudyResults& res) {
  const StudySpec& s = *res.study;
  std::ostringstream o;
  o << "# Method study\n\n";
  o << "Base spec: `" << s.base_source << "`; settled for " << num(s.settle_s)
    << " s at the base's "
    << "time step, then every run re-equilibrates " << num(s.reequilibrate_s)
    << " s under its own method and averages over a window of " << num(s.window_s) << " s. "
    << "Reference seeds: ";
  for (std::size_t k = 0; k < s.seeds.size(); ++k) o << (k ? ", " : "") << s.seeds[k];
  o << " (velocities perturbed by a relative " << num(s.perturbation_relative)
    << " from the seed); " << s.variant_seeds << " seed(s) per variant; " << res.reference.threads
    << " thread(s). Reference method: " << method_text(s.reference.method)
    << ". Study wall time: " << num(res.wall_s, 4) << " s.\n\n";

  o << "## Noise\n\n"
    << "Standard error of each metric from block averages, at the block length where the "
       "standard error against block length levels off (the plateau; `noise.csv` holds the "
       "whole curve), against the spread of the reference's seeds.\n\n"
    << "| metric | reference mean | plateau block (s) | plateau SE per seed | seed std | "
       "seed std / SE |\n|---|---|---|---|---|---|\n";
  for (const MetricNoise& n : res.noise) {
    o << "| " << n.metric << " | " << num(res.reference.metrics.at(n.metric).mean, 5) << " | ";
    if (n.series) {
      for (std::size_t k = 0; k < n.plateaus.size(); ++k) {
        o << (k ? ", " : "")
          << num(static_cast<double>(n.plateaus[k].block_samples) * res.observables_interval_s, 3)
          << (n.plateaus[k].reached ? "" : " (none)");
      }
      o << " | ";
      for (std::size_t k = 0; k < n.plateaus.size(); ++k) {
        o << (k ? ", " : "") << num(n.plateaus[k].stderr_of_mean, 3);
      }
      o << " | " << num(n.seed_std, 3) << " | "
        << num(n.rms_plateau_se > 0 ? n.seed_std / n.rms_plateau_se : kNaN, 3) << " |\n";
    } else {
      o << "- | - | " << num(n.seed_std, 3) << " | (seed spread only) |\n";
    }
  }
  o << "\nWith " << s.seeds.size() << " seeds the seed standard deviation is itself uncertain by "
    << "about " << num(100.0 / std::sqrt(2.0 * (static_cast<double>(s.seeds.size()) - 1.0)), 2)
    << " %, so a ratio between about "
    << num(1.0 - 2.0 / std::sqrt(2.0 * (static_cast<double>(s.seeds.size()) - 1.0)), 2) << " and "
    << num(1.0 + 2.0 / std::sqrt(2.0 * (static_cast<double>(s.seeds.size()) - 1.0)), 2)
    << " agrees with the block estimate. A plateau marked (none) was not reached within the "
       "window: that standard error is a lower bound.\n\n";

  auto table = [&](const std::vector<const StudyEntry*>& rows) {
    o << "| run | changes | outcome | wall s / sim. ms | particle-steps/s | max dev. % |";
    for (const std::string& m : s.metrics) o << " " << m << " % (SE) |";
    o << "\n|---|---|---|---|---|---|";
    for (std::size_t k = 0; k < s.metrics.size(); ++k) o << "---|";
    o << "\n";
    for (const StudyEntry* e : rows) {
      o << "| " << e->run->name << (e->on_front ? " *" : "")
        << (e == res.recommended ? " **R**" : "") << " | "
        << (e == &res.reference ? "" : method_text(e->run->changes)) << " | " << outcome_text(*e)
        << " | " << num(e->wall_s_per_simulated_ms, 3) << " | " << num(e->particle_steps_per_s, 3)
        << " | " << (e->ok ? num(e->max_deviation_percent, 3) : "") << " |";
      for (const std::string& m : s.metrics) {
        auto it = e->metrics.find(m);
        if (!e->ok || it == e->metrics.end() || !it->second.present) {
          o << " |";
        } else if (e == &res.reference) {
          o << " " << num(it->second.mean, 4) << " +- " << num(it->second.stderr_of_mean, 2)
            << " |";
        } else {
          o << " " << num(it->second.deviation_percent, 3) << " ("
            << num(it->second.deviation_se, 2) << (it->second.within_noise ? ", noise" : "")
            << ") |";
        }
      }
      o << "\n";
    }
  };
  o << "## The reference's convergence\n\n"
    << "Deviation of each check from the reference in percent and (in brackets) in combined "
       "standard errors; \"noise\": below "
    << num(s.within_noise) << " combined standard errors. The reference row gives the means "
    << "+- their standard errors.\n\n";
  std::vector<const StudyEntry*> conv{&res.reference};
  for (const auto& e : res.convergence) conv.push_back(&e);
  table(conv);
  bool converged = true;
  for (const auto& e : res.convergence) converged = converged && acceptable(e, s);
  o << "\n"
    << (converged ? "Every check is within noise or within " + num(s.tolerance_percent) +
                        " %: the reference is converged at this resolution."
                  : "At least one check differs from the reference by more than noise and " +
                        num(s.tolerance_percent) +
                        " %: the reference is not converged for that metric; a finer reference "
                        "(the check's setting) should be used for errors below that difference.")
    << "\n\n";

  o << "## Variants\n\n"
    << "`*`: on the Pareto front (no cheaper run has a smaller largest deviation); **R**: "
       "recommended. Failed variants give the engine's error: which check stopped the run and "
       "at which step. Their results are kept as `runs/NAME-seedK.failed.h5`.\n\n";
  std::vector<const StudyEntry*> rows{&res.reference};
  for (const auto& e : res.variants) rows.push_back(&e);
  table(rows);
  o << "\nFailures:\n\n";
  bool any = false;
  for (const auto& e : res.variants) {
    if (e.ok) continue;
    any = true;
    o << "- " << e.run->name << ": " << outcome_text(e) << ": " << e.failure->error_message << "\n";
  }
  if (!any) o << "- none\n";
  o << "\n## Pareto front\n\n";
  std::vector<const StudyEntry*> front;
  for (const StudyEntry* e : rows) {
    if (e->on_front) front.push_back(e);
  }
  std::sort(front.begin(), front.end(), [](const StudyEntry* a, const StudyEntry* b) {
    return a->wall_s_per_simulated_ms < b->wall_s_per_simulated_ms;
  });
  for (const StudyEntry* e : front) {
    o << "- " << e->run->name << ": " << num(e->wall_s_per_simulated_ms, 3)
      << " wall s per simulated ms, largest deviation " << num(e->max_deviation_percent, 3)
      << " %\n";
  }
  o << "\n## Recommended settings\n\n" << res.recommendation << "\n\n";
  o << "The noise line of `study.svg` (" << num(res.noise_line_percent, 3)
    << " %) is the median over the compared metrics of the smallest deviation a one-seed "
       "variant can tell from noise; deviations below it are not errors.\n";
  return o.str();
}

}  // namespace magbrush
