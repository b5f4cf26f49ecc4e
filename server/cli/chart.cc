// `magbrush chart SWEEP_ID (--paper DIR | [--x POINTER] [--y METRIC] [--fit] -o FILE.svg)`:
// a sweep's charts from its summary table on a server, as standalone SVG files drawn by the
// dashboard's own chart code (server/http/sweep_charts.h): --paper writes every figure of the
// paper the sweep's axes allow as DIR/<id>.svg; otherwise one metric against one swept
// parameter, with error bars from its standard error and optionally the least-squares line.
#include <cstdio>
#include <filesystem>

#include "core/error.h"
#include "io/text_file.h"
#include "server/cli/client_options.h"
#include "server/cli/command_registry.h"
#include "server/cli/sweep_summary.h"
#include "server/http/sweep_charts.h"

namespace magbrush {
namespace {

namespace fs = std::filesystem;

struct ChartFlags {
  std::string id;
  ClientOptions client;
  std::string x, y, out, paper_dir;
  bool fit = false;
};

// Through a temporary file and a rename (a killed run leaves no half-written chart).
void write_file(const fs::path& path, const std::string& text) {
  if (path.has_parent_path()) fs::create_directories(path.parent_path());
  write_text_atomically(path.string(), text);
}

// The fit's line of text: "slope ..., intercept ..., R^2 = ... (n points)".
std::string fit_text(const http::LinearFit& f) {
  char text[160];
  std::snprintf(text, sizeof text, "slope %.6g, intercept %.6g, R^2 = %.4f (%zu points)", f.slope,
                f.intercept, f.r2, f.n);
  return text;
}

void chart(const ChartFlags& f) {
  if (f.paper_dir.empty() == f.out.empty())
    throw Error(Code::kInvalidInput, "give either --paper DIR or -o FILE.svg");
  ApiClient c = f.client.connect();
  const std::vector<std::string> axes = fetch_sweep_axes(c, f.id);
  const http::SweepTable s = http::sweep_table(fetch_summary(c, f.id), axes);
  if (s.table.rows.empty())
    throw Error(Code::kInvalidInput,
                "sweep " + f.id + " has no succeeded job yet: nothing to draw");
  if (!f.paper_dir.empty()) {
    const auto figures = http::paper_figures(s);
    if (figures.empty())
      throw Error(Code::kInvalidInput,
                  "sweep " + f.id + " varies none of the paper's parameters (its axes: " +
                      http::list_text(s.axes) + "); draw one chart with --x, --y and -o");
    for (const auto& fig : figures) {
      const fs::path path = fs::path(f.paper_dir) / (fig.id + ".svg");
      write_file(path, http::chart_svg_document(fig.chart));
      std::printf("%s: %s\n", path.string().c_str(), fig.caption.c_str());
    }
    return;
  }
  std::string x = f.x.empty() && !s.axes.empty() ? s.axes.front() : f.x;
  std::string y = f.y;
  if (y.empty()) y = s.column("carriers_in_nip_mean") >= 0 ? "carriers_in_nip_mean" : "";
  if (!http::contains(s.axes, x))
    throw Error(Code::kInvalidInput, "--x \"" + x + "\" is not a swept parameter of sweep " + f.id +
                                         "; its parameters are " + http::list_text(s.axes));
  if (!http::contains(s.metrics, y))
    throw Error(Code::kInvalidInput, "--y \"" + y + "\" is not a metric of sweep " + f.id +
                                         "; its metrics are " + http::list_text(s.metrics));
  http::Chart chart = http::sweep_chart(s, x, y, y + " against " + http::last_token(x));
  std::string note;
  if (f.fit) {
    chart.fit = http::fit_all_points(chart);
    note = chart.fit ? ": least squares " + fit_text(*chart.fit)
                     : ": no fit (needs two points at different x)";
  }
  write_file(f.out, http::chart_svg_document(chart));
  std::printf("%s: %s against %s%s\n", f.out.c_str(), y.c_str(), x.c_str(), note.c_str());
}

const CommandRegistrar reg("chart", [](cli::App& app) {
  auto f = std::make_shared<ChartFlags>();
  cli::App* c = app.add_subcommand("chart", "Draw a sweep's charts as SVG files");
  c->add_option("sweep", f->id, "Sweep id")->required();
  c->add_option("--paper", f->paper_dir,
                "Write every paper figure the sweep allows into this directory (<id>.svg)");
  c->add_option("--x", f->x, "Swept parameter (JSON pointer; default: the first axis)");
  c->add_option("--y", f->y, "Summary metric (default: carriers_in_nip_mean)");
  c->add_flag("--fit", f->fit, "Draw and print the least-squares line");
  c->add_option("-o,--output", f->out, "SVG file to write");
  f->client.add_to(*c);
  c->callback([f] { chart(*f); });
});

}  // namespace
}  // namespace magbrush
