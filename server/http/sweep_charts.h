// The charts of a sweep's summary table: any metric against any swept parameter, and the
// paper's figures that the sweep's axes allow (Mio et al. 2008: Table I, Figs 10, 11, 14, 16).
// One place for both users: the dashboard's sweep page (dashboard_sweep.cc) draws them inline,
// `magbrush chart` (server/cli/chart.cc) writes them as SVG files.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "jobs/queue.h"
#include "server/http/dashboard_chart.h"

namespace magbrush::http {

// The last token of a JSON pointer ("/magnets/counter_magnet/angle_deg" -> "angle_deg").
std::string last_token(const std::string& pointer);
// Whether `v` holds `x`.
bool contains(const std::vector<std::string>& v, const std::string& x);
// "a, b, c" ("(none)" for no names), for messages that list the allowed names.
std::string list_text(const std::vector<std::string>& names);

// The summary table with its columns sorted into the sweep's axes and the metrics.
struct SweepTable {
  SummaryTable table;
  std::vector<std::string> axes;     // swept pointers that are columns, in the sweep's order
  std::vector<std::string> metrics;  // the other columns but job_id
  // The index of the column `name`, -1 if there is none.
  int column(const std::string& name) const;
};

// `table` split by the sweep's swept pointers `sweep_axes` (those without a column are left out).
SweepTable sweep_table(SummaryTable table, const std::vector<std::string>& sweep_axes);

// The chart of metric `y` against axis `x` (both columns of `s`): one series per combination
// of the other axes that vary, error bars from the metric's _stderr column (for a y named
// <name>_mean), named x ticks for an axis whose values are not all numbers (the counter
// magnet's installed flag: without / with).
Chart sweep_chart(const SweepTable& s, const std::string& x, const std::string& y,
                  const std::string& title);

// The least-squares line through every point of every series of `chart` (fit_line()).
std::optional<LinearFit> fit_all_points(const Chart& chart);

// One of the paper's figures: `id` names it (a file name stem, an HTML id), `caption` is plain
// text ("R^2" for the coefficient of determination).
struct PaperFigure {
  std::string id;
  Chart chart;
  std::string caption;
};

// The paper's figures the sweep allows, in this order: nip count and shear against the
// installation angle (fig-nip-angle, fig-shear-angle; Figs 10, 11), shear against the
// coercivity ratio with its least-squares line (fig-shear-coercivity, Fig. 14), the field
// fluctuation against the ratio (fig-field-coercivity, Fig. 16), the nip count and shear
// without / with the counter magnet (table1-nip, table1-shear; Table I).
std::vector<PaperFigure> paper_figures(const SweepTable& s);

}  // namespace magbrush::http
