// `magbrush profile RESULT.h5 [RESULT.h5 ...] -o profile.svg [--label A --label B ...] [--csv]`
//
// The brush speed against the angle on the magnet roll: per angle bin of the sector, the mean
// over the statistics window of the bin's mean |v| / v_s (the result's
// /statistics/speed_ratio_sum / speed_ratio_count, docs/results.md), one line per result,
// with the nip window shaded. The paper shows this contrast as coloured snapshots (Mio et al.
// 2008, Figs 5, 9, 13: without the counter magnet the brush moves near v_s; with it the
// carriers just before the nip accelerate past 1.5 v_s and stagnate in the nip); here it is
// averaged over the window, so two runs can be compared bin by bin. --csv prints the profile
// (angle_deg, then one column per result) on standard output.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "core/error.h"
#include "io/result_reader.h"
#include "io/text_file.h"
#include "jobs/job_spec.h"
#include "scene/nip_scene.h"
#include "server/cli/command_registry.h"
#include "server/http/dashboard_chart.h"

namespace magbrush {
namespace {

namespace fs = std::filesystem;

struct ProfileOptions {
  std::vector<std::string> results;
  std::vector<std::string> labels;
  std::string output;
  bool csv = false;
};

struct Profile {
  std::vector<double> centre_deg;
  std::vector<double> ratio;  // NaN where the bin never held a carrier
  double nip_half_angle_deg = 0.0;
};

Profile read_profile(const std::string& path) {
  const ResultReader reader(path);
  if (reader.status() != "complete") {
    std::fprintf(stderr, "magbrush profile: warning: %s is '%s', not complete\n", path.c_str(),
                 reader.status().c_str());
  }
  const JobSpec spec = parse_job_spec(reader.job_spec());
  const std::vector<double> sum = reader.file().read_doubles("/statistics/speed_ratio_sum");
  const std::vector<double> count = reader.file().read_doubles("/statistics/speed_ratio_count");
  if (sum.size() != count.size() || sum.empty()) {
    throw Error(Code::kInvalidInput, path + ": /statistics/speed_ratio_sum and _count have " +
                                         std::to_string(sum.size()) + " and " +
                                         std::to_string(count.size()) + " bins");
  }
  Profile p;
  p.centre_deg = profile_bin_centres_deg(spec);
  if (p.centre_deg.size() != sum.size()) {
    throw Error(Code::kInvalidInput, path + ": " + std::to_string(sum.size()) +
                                         " speed-profile bins, but its spec's /outputs/angle_bins "
                                         "is " +
                                         std::to_string(p.centre_deg.size()));
  }
  p.nip_half_angle_deg = spec.outputs.nip_half_angle_deg;
  for (std::size_t b = 0; b < sum.size(); ++b)
    p.ratio.push_back(count[b] > 0 ? sum[b] / count[b] : std::nan(""));
  return p;
}

void run_profile(const ProfileOptions& o) {
  if (!o.labels.empty() && o.labels.size() != o.results.size()) {
    throw Error(Code::kInvalidInput, "--label given " + std::to_string(o.labels.size()) +
                                         " times for " + std::to_string(o.results.size()) +
                                         " results: give one per result, or none");
  }
  std::vector<Profile> profiles;
  for (const auto& r : o.results) {
    profiles.push_back(read_profile(r));
    if (profiles.back().centre_deg != profiles.front().centre_deg) {
      throw Error(Code::kInvalidInput, r + ": its angle bins differ from those of " +
                                           o.results.front() +
                                           " (another sector or bin count): draw them apart");
    }
  }
  http::Chart chart;
  char title[160];
  std::snprintf(title, sizeof title,
                "Brush speed over the sector, mean over the statistics window (shaded: the nip, "
                "+-%g deg)",
                profiles[0].nip_half_angle_deg);
  chart.title = title;
  chart.x_label = "angle on the magnet roll (deg)";
  chart.y_label = "|v| / v_s";
  chart.window_x = std::pair{-profiles[0].nip_half_angle_deg, profiles[0].nip_half_angle_deg};
  for (std::size_t k = 0; k < profiles.size(); ++k) {
    http::ChartSeries s;
    s.label = o.labels.empty() ? fs::path(o.results[k]).stem().string() : o.labels[k];
    s.line = true;
    for (std::size_t b = 0; b < profiles[k].ratio.size(); ++b) {
      if (std::isfinite(profiles[k].ratio[b]))
        s.points.push_back({.x = profiles[k].centre_deg[b], .y = profiles[k].ratio[b]});
    }
    chart.series.push_back(std::move(s));
  }
  if (!o.output.empty()) {
    const fs::path out(o.output);
    if (out.has_parent_path()) fs::create_directories(out.parent_path());
    write_text_atomically(o.output, http::chart_svg_document(chart));
    std::fprintf(stderr, "%s: |v|/v_s against the angle, %zu result(s), nip +-%g deg shaded\n",
                 o.output.c_str(), profiles.size(), profiles[0].nip_half_angle_deg);
  }
  if (o.csv) {
    std::printf("angle_deg");
    for (const auto& s : chart.series) std::printf(",%s", s.label.c_str());
    std::printf("\n");
    for (std::size_t b = 0; b < profiles[0].centre_deg.size(); ++b) {
      std::printf("%.6g", profiles[0].centre_deg[b]);
      for (const auto& p : profiles) {
        if (b < p.ratio.size() && std::isfinite(p.ratio[b])) {
          std::printf(",%.6g", p.ratio[b]);
        } else {
          std::printf(",");
        }
      }
      std::printf("\n");
    }
  }
}

const CommandRegistrar reg("profile", [](cli::App& app) {
  auto o = std::make_shared<ProfileOptions>();
  cli::App* c = app.add_subcommand(
      "profile", "Draw the brush speed |v|/v_s against the angle of one or more results (SVG)");
  c->add_option("results", o->results, "result files (RESULT.h5)")->required();
  c->add_option("--label", o->labels, "legend text of each result, in order (default: file stem)");
  c->add_option("-o,--output", o->output, "SVG file to write");
  c->add_flag("--csv", o->csv, "print the profile as CSV (angle_deg, one column per result)");
  c->callback([o] {
    if (o->output.empty() && !o->csv) throw Error(Code::kInvalidInput, "give -o FILE.svg or --csv");
    run_profile(*o);
  });
});

}  // namespace
}  // namespace magbrush
