// `magbrush field SPEC.json -o FIELD.h5 [--csv FILE] [--png FILE] [--svg FILE] [--no-counter]`:
// the magnets' static field on the spec's field-map grid (/outputs/field_map, around the nip),
// written to HDF5 (layout: engine/io/field_grid_writer.h) and optionally as CSV and pictures.
// With the counter magnet installed (and no --no-counter) both configurations are written:
// /fields/magnetic (the spec's magnets) and /fields/magnetic_without_counter, and the picture
// has two panels, without and with the counter magnet, on one colour scale.
// Prints a one-line JSON summary (sleeve field at the main pole, nip field) on stdout.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/error.h"
#include "core/units.h"
#include "io/field_grid_writer.h"
#include "io/hdf5_file.h"
#include "jobs/job_spec.h"
#include "jobs/json_input.h"
#include "scene/scene_builder.h"
#include "server/cli/command_registry.h"
#include "server/http/result_pictures.h"

namespace magbrush {
namespace {

struct FieldOptions {
  std::string spec_path, output, csv, png, svg;
  bool no_counter = false;
};

struct Case {
  std::string group, title;
  bool counter;
  MagnetAssembly magnets;
  SampledField field;
};

void write_csv(const std::string& path, const std::vector<Case>& cases) {
  std::ofstream out(path);
  if (!out) throw Error(Code::kIo, "cannot write CSV file '" + path + "'");
  out << "x_m,y_m,inside_magnet";
  for (const Case& c : cases) {
    const std::string suffix = c.group == "magnetic" ? "" : "_without_counter";
    out << ",B_x_T" << suffix << ",B_y_T" << suffix << ",B_abs_T" << suffix;
  }
  out << "\n";
  out.precision(9);
  const SampledField& f0 = cases[0].field;
  for (std::size_t j = 0; j < f0.ny(); ++j) {
    for (std::size_t i = 0; i < f0.nx(); ++i) {
      const std::size_t k = j * f0.nx() + i;
      out << f0.x_m[i] << "," << f0.y_m[j] << "," << f0.inside_magnet[k];
      for (const Case& c : cases)
        out << "," << c.field.B_x_T[k] << "," << c.field.B_y_T[k] << "," << c.field.B_abs_T[k];
      out << "\n";
    }
  }
  if (!out) throw Error(Code::kIo, "writing CSV file '" + path + "' failed");
}

void run_field(const FieldOptions& o) {
  const nlohmann::json spec = read_json_file(o.spec_path);
  const JobSpec job = parse_job_spec(spec);
  const RollGeometry geometry = job.geometry.roll_geometry();
  const bool installed = job.magnets.counter_magnet.installed;
  const std::string magnets_json = to_json(job.magnets).dump();

  std::vector<Case> cases;
  auto add = [&](const std::string& group, const std::string& title, bool counter) {
    SpecFieldMap map = spec_field_map(job, counter);
    cases.push_back({group, title, counter, std::move(map.magnets), std::move(map.field)});
  };
  if (installed && !o.no_counter) {
    add("magnetic", "with counter magnet", true);
    add("magnetic_without_counter", "without counter magnet", false);
  } else {
    add("magnetic", "without counter magnet", false);
  }

  {
    AtomicFile file(o.output);
    H5Group fields = file.file().require_group("fields");
    for (const Case& c : cases) {
      H5Group g = fields.create_group(c.group);
      write_sampled_field(g, c.field, c.magnets, c.counter, magnets_json);
    }
    file.file().set_attribute("magnets", magnets_json);
    file.commit();
  }
  if (!o.csv.empty()) write_csv(o.csv, cases);
  if (!o.png.empty() || !o.svg.empty()) {
    std::vector<FieldPictureCase> pictured;
    for (auto it = cases.rbegin(); it != cases.rend(); ++it)  // without first, then with
      pictured.push_back({it->title, &it->magnets, &it->field});
    if (!o.png.empty()) render_field_picture(job, pictured, o.png);
    if (!o.svg.empty()) render_field_picture(job, pictured, o.svg);
  }

  // Summary: radial field on the sleeve at the main pole (the reference pole of the counter
  // magnet, default N2), and B_x at mid-gap on the line of centres.
  double pole_deg = 0.0;
  for (const PoleConfig& p : job.magnets.magnet_roll.poles)
    if (p.name == job.magnets.counter_magnet.reference_pole) pole_deg = p.angle_deg;
  const double t = pole_deg * kPi / 180;
  const Vec3 rhat(std::cos(t), std::sin(t), 0);
  nlohmann::json summary = {{"output", o.output},
                            {"grid", {{"nx", cases[0].field.nx()}, {"ny", cases[0].field.ny()}}}};
  for (const Case& c : cases) {
    const double br = c.magnets.sample(geometry.magnet_roll_radius_m * rhat).B_T.dot(rhat);
    const double bgap =
        c.magnets.sample(Vec3(geometry.magnet_roll_radius_m + 0.5 * geometry.gap_m, 0, 0)).B_T.x();
    summary[c.group] = {{"sleeve_radial_B_at_main_pole_T", br}, {"mid_gap_B_x_T", bgap}};
  }
  std::cout << summary.dump() << std::endl;
}

const CommandRegistrar kField("field", [](cli::App& app) {
  auto o = std::make_shared<FieldOptions>();
  auto* c = app.add_subcommand(
      "field", "Static field of the magnets around the nip (HDF5, CSV, PNG/SVG maps)");
  c->add_option("spec", o->spec_path,
                "job spec (JSON); uses /geometry, /magnets, /outputs/field_map")
      ->required();
  c->add_option("-o,--output", o->output, "HDF5 file to write")->required();
  c->add_option("--csv", o->csv, "also write the grid as CSV");
  c->add_option("--png", o->png, "also render a PNG map");
  c->add_option("--svg", o->svg, "also render an SVG map");
  c->add_flag("--no-counter", o->no_counter, "leave the counter magnet out");
  c->callback([o] { run_field(*o); });
});

}  // namespace
}  // namespace magbrush
