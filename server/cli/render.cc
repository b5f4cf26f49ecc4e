// `magbrush render RESULT.h5 [--snapshot K] -o brush.png [--view velocity|potential]`
//
// The pictures are drawn by server/http/result_pictures.h (shared with the dashboard):
// velocity (default): the brush in the cross-section, each carrier coloured by its speed over
//   the sleeve speed, |v| / v_s from 0.5 to 1.5, like Figs 5 and 9 of Mio et al. 2008. The
//   carriers are rasterised on a fine grid (looking along z; nearer carriers, larger z, on
//   top) and drawn through the heat-map renderer with the roll outlines.
// potential: the potential snapshot nearest in time, with equipotential lines every 100 V and
//   the carrier outlines, like Figs 15-16.
// PNG or SVG by the extension of -o.
#include <algorithm>
#include <cmath>
#include <iostream>
#include <memory>
#include <numeric>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/units.h"
#include "io/result_reader.h"
#include "jobs/job_spec.h"
#include "server/cli/command_registry.h"
#include "server/http/result_pictures.h"

namespace magbrush {
namespace {

struct RenderOptions {
  std::string result;
  std::string output;
  std::int64_t snapshot = -1;
  std::string view = "velocity";
  std::vector<double> region_mm;  // x_min, x_max, y_min, y_max
  int width_px = 900;
};

void run_render(const RenderOptions& o) {
  const ResultReader reader(o.result);
  if (reader.status() != "complete") {
    std::cerr << "magbrush render: warning: the result is '" << reader.status()
              << "', not complete\n";
  }
  ResultPictureOptions p;
  p.snapshot = o.snapshot;
  p.view = o.view;
  p.width_px = o.width_px;
  if (!o.region_mm.empty()) {
    if (o.region_mm.size() != 4 || !(o.region_mm[0] < o.region_mm[1]) ||
        !(o.region_mm[2] < o.region_mm[3])) {
      throw Error(Code::kInvalidInput,
                  "--region needs x_min,x_max,y_min,y_max in mm with min < max");
    }
    p.region_m = std::array<double, 4>{1e-3 * o.region_mm[0], 1e-3 * o.region_mm[1],
                                       1e-3 * o.region_mm[2], 1e-3 * o.region_mm[3]};
  }
  render_result_picture(reader, p, o.output);
  std::cout << o.output << "\n";
}

CommandRegistrar reg("render", [](cli::App& app) {
  auto o = std::make_shared<RenderOptions>();
  cli::App* c = app.add_subcommand(
      "render", "Draw a result snapshot: the brush coloured by |v|/v_s, or the equipotentials");
  c->add_option("result", o->result, "result file (RESULT.h5)")->required();
  c->add_option("--snapshot", o->snapshot, "snapshot index; negative counts from the end")
      ->capture_default_str();
  c->add_option("-o,--output", o->output, "picture to write (.png or .svg)")->required();
  c->add_option("--view", o->view, "velocity or potential")->capture_default_str();
  c->add_option("--region", o->region_mm,
                "velocity view: x_min,x_max,y_min,y_max in mm (default: around the carriers)")
      ->delimiter(',');
  c->add_option("--width", o->width_px, "panel width in pixels")->capture_default_str();
  c->callback([o] { run_render(*o); });
});

}  // namespace
}  // namespace magbrush
