#include "server/http/sweep_charts.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include "jobs/json_input.h"
#include "server/http/html.h"

namespace magbrush::http {
namespace {

using json = nlohmann::json;

constexpr const char* kAnglePointer = "/magnets/counter_magnet/angle_deg";
constexpr const char* kCoercivityPointer = "/magnets/counter_magnet/coercivity_ratio";
constexpr const char* kInstalledPointer = "/magnets/counter_magnet/installed";
constexpr const char* kNip = "carriers_in_nip_mean";
constexpr const char* kShear = "shear_per_contact_uN_mean";
constexpr const char* kFieldFluctuation = "field_fluctuation_relative_std";

// "angle_deg = 5"; the installed flag (0 / 1 in the summary table) as without / with.
std::string axis_value_text(const std::string& pointer, const json& v) {
  if (pointer == kInstalledPointer && (v.is_boolean() || v.is_number()))
    return (v.is_boolean() ? v.get<bool>() : v.get<double>() != 0) ? "with counter magnet"
                                                                   : "without counter magnet";
  return last_token(pointer) + " = " + html::value_text(v);
}

}  // namespace

std::string last_token(const std::string& pointer) {
  const auto at = pointer.rfind('/');
  return at == std::string::npos ? pointer : pointer.substr(at + 1);
}

bool contains(const std::vector<std::string>& v, const std::string& x) {
  return std::find(v.begin(), v.end(), x) != v.end();
}

std::string list_text(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out.empty() ? "(none)" : out;
}

int SweepTable::column(const std::string& name) const {
  for (std::size_t c = 0; c < table.columns.size(); ++c)
    if (table.columns[c] == name) return int(c);
  return -1;
}

SweepTable sweep_table(SummaryTable table, const std::vector<std::string>& sweep_axes) {
  SweepTable s;
  s.table = std::move(table);
  for (const auto& a : sweep_axes)
    if (s.column(a) >= 0 && !contains(s.axes, a)) s.axes.push_back(a);
  for (const auto& c : s.table.columns)
    if (c != "job_id" && !contains(s.axes, c)) s.metrics.push_back(c);
  return s;
}

Chart sweep_chart(const SweepTable& s, const std::string& x, const std::string& y,
                  const std::string& title) {
  Chart c;
  c.title = title;
  c.x_label = x;
  c.y_label = y;
  const int xc = s.column(x), yc = s.column(y), job = s.column("job_id");
  std::string err_name;
  if (y.size() > 5 && y.compare(y.size() - 5, 5, "_mean") == 0)
    err_name = y.substr(0, y.size() - 5) + "_stderr";
  const int ec = err_name.empty() ? -1 : s.column(err_name);
  const auto& rows = s.table.rows;
  // The x axis: numeric, or named values in order.
  const bool numeric = std::all_of(rows.begin(), rows.end(), [xc](const auto& r) {
    return r[xc].is_number() || r[xc].is_null();
  });
  std::map<std::string, double> named;
  if (x == kInstalledPointer) {  // stored as 0 / 1 in the summary table
    c.x_names = {{0.0, "without counter magnet"}, {1.0, "with counter magnet"}};
  }
  if (!numeric) {
    c.x_names.clear();
    std::vector<json> values;
    for (const auto& r : rows)
      if (std::find(values.begin(), values.end(), r[xc]) == values.end()) values.push_back(r[xc]);
    std::sort(values.begin(), values.end());
    for (const json& v : values) {
      const double at = double(named.size());
      named[dump_json(v)] = at;
      std::string name = html::value_text(v);
      if (x == kInstalledPointer && v.is_boolean())
        name = v.get<bool>() ? "with counter magnet" : "without counter magnet";
      c.x_names.emplace_back(at, name);
    }
  }
  // The other axes that vary split the points into series.
  std::vector<int> split;
  for (const auto& a : s.axes) {
    const int ac = s.column(a);
    if (ac == xc) continue;
    const bool varies = std::any_of(rows.begin(), rows.end(),
                                    [&](const auto& r) { return r[ac] != rows.front()[ac]; });
    if (varies) split.push_back(ac);
  }
  std::map<std::string, ChartSeries> series;
  for (const auto& r : rows) {
    if (!r[yc].is_number() || r[xc].is_null()) continue;
    std::string label;
    for (int ac : split)
      label += (label.empty() ? "" : ", ") + axis_value_text(s.table.columns[ac], r[ac]);
    ChartPoint p;
    p.x = numeric ? r[xc].get<double>() : named[dump_json(r[xc])];
    p.y = r[yc].get<double>();
    p.y_err = ec >= 0 && r[ec].is_number() ? std::abs(r[ec].get<double>()) : 0.0;
    p.job_id = r[job].is_number_integer() ? r[job].get<std::int64_t>() : 0;
    ChartSeries& out = series[label];
    out.label = label;
    out.points.push_back(p);
  }
  for (auto& [label, one] : series) c.series.push_back(std::move(one));
  return c;
}

std::optional<LinearFit> fit_all_points(const Chart& chart) {
  std::vector<ChartPoint> all;
  for (const auto& series : chart.series)
    all.insert(all.end(), series.points.begin(), series.points.end());
  return fit_line(all);
}

std::vector<PaperFigure> paper_figures(const SweepTable& s) {
  struct Kind {
    const char *id, *axis, *metric, *title, *caption;
    bool fit;  // with the least-squares line, its numbers appended to the caption
  };
  static const Kind kKinds[] = {
      {"fig-nip-angle", kAnglePointer, kNip, "Carriers in the nip against angle",
       "Mean carriers in the nip against the counter magnet's installation angle theta_c (Mio "
       "et al. 2008, Fig. 10); bars: standard errors of the mean.",
       false},
      {"fig-shear-angle", kAnglePointer, kShear, "Shear per contact against angle",
       "Mean shear force per brush contact on the development roll against theta_c (Fig. 11); "
       "bars: standard errors.",
       false},
      {"fig-shear-coercivity", kCoercivityPointer, kShear, "Shear per contact against coercivity",
       "Shear per contact against the coercivity ratio of the counter magnet (Fig. 14), with the "
       "least-squares line",
       true},
      {"fig-field-coercivity", kCoercivityPointer, kFieldFluctuation,
       "Field fluctuation against coercivity",
       "Relative standard deviation of the normal electric field on the development roll around "
       "the nip (normalised by the carrier-free field) against the coercivity ratio; the paper "
       "shows the potential fluctuating more as the ratio grows (Fig. 16).",
       false},
      {"table1-nip", kInstalledPointer, kNip, "Carriers in the nip, without / with",
       "Carriers in the nip without and with the counter magnet (Table I); bars: standard "
       "errors.",
       false},
      {"table1-shear", kInstalledPointer, kShear, "Shear per contact, without / with",
       "Shear per contact without and with the counter magnet (Table I); bars: standard errors.",
       false},
  };
  std::vector<PaperFigure> out;
  for (const Kind& k : kKinds) {
    if (!contains(s.axes, k.axis) || !contains(s.metrics, k.metric)) continue;
    PaperFigure f{k.id, sweep_chart(s, k.axis, k.metric, k.title), k.caption};
    if (k.fit) {
      f.chart.fit = fit_all_points(f.chart);
      if (f.chart.fit) {
        char text[160];
        std::snprintf(text, sizeof text,
                      ": slope %.4g uN per unit ratio, intercept %.4g uN, R^2 = %.3f (%zu points).",
                      f.chart.fit->slope, f.chart.fit->intercept, f.chart.fit->r2, f.chart.fit->n);
        f.caption += text;
      } else {
        f.caption += " (needs two points at different ratios).";
      }
    }
    out.push_back(std::move(f));
  }
  return out;
}

}  // namespace magbrush::http
