#include "io/result_writer.h"

#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "core/error.h"
#include "io/text_file.h"
#include "io/xdmf.h"

namespace magbrush {
namespace {

namespace fs = std::filesystem;

std::span<const double> flat(const std::vector<Vec3>& v) {
  static_assert(sizeof(Vec3) == 3 * sizeof(double));
  return {v.empty() ? nullptr : v.front().data(), 3 * v.size()};
}

[[noreturn]] void misuse(const std::string& what) {
  throw Error(Code::kInternal, "result writer: " + what, Where{.model = "result_writer"});
}

// The copy of the partial file taken right after the last checkpoint's flush: the one state of
// it known to be whole. A process killed between flushes leaves its live partial file in any
// state, because HDF5 rewrites metadata in place and reuses freed space: a worker killed in
// the soak (scripts/soak) left files whose adopted snapshot rows pointed at another dataset's
// chunks, or whose chunks no longer inflated. Only this copy is ever resumed.
std::string resume_path(const std::string& result_path) { return result_path + ".resume"; }

// Copies `from` to `to` through `<to>.part-<pid>` and a rename; Error(kIo), saying so when the
// file system is full, with nothing left behind.
void copy_atomically(const std::string& from, const std::string& to) {
  const std::string part = to + ".part-" + std::to_string(::getpid());
  std::error_code ec;
  fs::copy_file(from, part, fs::copy_options::overwrite_existing, ec);
  if (!ec) fs::rename(part, to, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(part, ignored);
    const bool full = ec == std::errc::no_space_on_device || ec.value() == EDQUOT;
    throw Error(Code::kIo,
                full ? std::string(kNoSpaceLeft) + " (the file system holding '" + part +
                           "' is full): cannot keep the checkpoint's copy of '" + from + "'"
                     : "cannot copy '" + from + "' to '" + to + "': " + ec.message(),
                Where{.model = "result_writer"});
  }
}

// Every group below `g` (recursively, `g` included) that is an H5MD time series.
void find_series(const H5Group& g, std::vector<std::string>& out, const std::string& path) {
  if (g.contains("step") && g.contains("time") && g.contains("value")) out.push_back(path);
  for (const std::string& name : g.members()) {
    if (g.is_group(name)) find_series(g.open_group(name), out, path + "/" + name);
  }
}

}  // namespace

std::string ResultWriter::failed_path(const std::string& result_path) {
  fs::path p(result_path);
  return (p.parent_path() / (p.stem().string() + ".failed" + p.extension().string())).string();
}

std::string ResultWriter::xdmf_path(const std::string& result_path) {
  fs::path p(result_path);
  return (p.parent_path() / (p.stem().string() + ".xdmf")).string();
}

ResultWriter::ResultWriter(const std::string& result_path, const ResultHeader& header)
    : result_path_(result_path),
      atomic_(std::make_unique<AtomicFile>(result_path)),
      header_(header) {
  H5File& f = file();
  set_status("running");
  f.set_attribute("magbrush_deflate_level", header.deflate_level);
  f.set_attribute("magbrush_write_xdmf", header.write_xdmf ? 1 : 0);

  // H5MD 1.1 root: h5md/{author, creator}.
  H5Group h5md = f.create_group("h5md");
  const std::vector<std::int64_t> version = {1, 1};
  h5md.set_attribute("version", std::span<const std::int64_t>(version));
  f.require_group("h5md/author").set_attribute("name", header.author);
  H5Group creator = f.require_group("h5md/creator");
  creator.set_attribute("name", "magbrush");
  creator.set_attribute("version", header.creator_version);
  creator.set_attribute("git_revision", header.creator_git_revision);

  // The box: 3D, rectangular; boundary per axis.
  H5Group box = f.require_group("particles/carriers/box");
  box.set_attribute("dimension", 3);
  std::vector<std::string> boundary;
  for (bool p : header.box.periodic) boundary.push_back(p ? "periodic" : "none");
  box.set_attribute("boundary", boundary);
  const Vec3 edges = header.box.length();
  box.write("edges", std::span<const double>(edges.data(), 3), {3}).set_units("m");
  box.write("offset", std::span<const double>(header.box.lo.data(), 3), {3}).set_units("m");

  H5Group params = f.create_group("parameters");
  params.write_string("job_spec", header.canonical_spec.dump()).set_attribute("format", "json");
  f.create_group("observables");
  f.create_group("fields");
}

ResultWriter::ResultWriter(const std::string& result_path, const std::string& partial, Resume)
    : result_path_(result_path), atomic_(std::make_unique<AtomicFile>(result_path, partial)) {
  H5File& f = file();
  header_.deflate_level = static_cast<int>(f.attribute_int64("magbrush_deflate_level"));
  header_.write_xdmf = f.attribute_int64("magbrush_write_xdmf") != 0;
  header_.canonical_spec = nlohmann::json::parse(f.read_string("parameters/job_spec"));
  resumed_from_ = read_checkpoint(f);
  cut_series_after(resumed_from_->step);
  if (f.contains("particles/carriers/position/value")) {
    const auto dims = f.open_dataset("particles/carriers/position/value").shape();
    particle_count_ = static_cast<std::int64_t>(dims.at(1));
  }
}

ResultWriter::~ResultWriter() = default;  // AtomicFile removes an uncommitted temp file

std::unique_ptr<ResultWriter> ResultWriter::resume(const std::string& result_path) {
  std::error_code ec;
  // The live partial files of earlier processes are not trusted (resume_path): they go, and so
  // do the checkpoint copies and XDMF sidecars that a process killed while writing them left.
  for (const std::string& c : AtomicFile::partial_files(result_path)) fs::remove(c, ec);
  const std::string copy = resume_path(result_path);
  const fs::path parent = fs::path(copy).has_parent_path() ? fs::path(copy).parent_path() : ".";
  const std::string unfinished = fs::path(copy).filename().string() + ".part-";
  const std::string sidecar = fs::path(xdmf_path(result_path)).filename().string() + ".tmp-";
  for (const auto& e : fs::directory_iterator(parent, ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind(unfinished, 0) == 0 || name.rfind(sidecar, 0) == 0) fs::remove(e.path(), ec);
  }
  if (!fs::exists(copy, ec)) return nullptr;
  bool usable = false;
  try {
    const H5File f = H5File::open_read_only(copy);
    usable = has_checkpoint(f);
  } catch (const Error&) {
    usable = false;  // not HDF5 or damaged: not resumable
  }
  if (!usable) {
    fs::remove(copy, ec);
    return nullptr;
  }
  // Adopted as a copy: the checkpoint stays resumable until this run has written its next one.
  const std::string adopted = result_path + ".tmp-adopt-" + std::to_string(::getpid());
  copy_atomically(copy, adopted);
  return std::unique_ptr<ResultWriter>(new ResultWriter(result_path, adopted, Resume{}));
}

void ResultWriter::set_status(const std::string& status) {
  file().set_attribute("magbrush_status", status);
}

H5Group ResultWriter::series(const std::string& path, H5Group::ElementType type,
                             const std::vector<hsize_t>& inner, const std::string& units,
                             int deflate) {
  H5File& f = file();
  if (f.contains(path)) return f.open_group(path);
  H5Group g = f.require_group(path);
  hsize_t row = 1;
  for (hsize_t n : inner) row *= n;
  // About 64 KiB per chunk, at least one row.
  const hsize_t rows = std::max<hsize_t>(1, 8192 / std::max<hsize_t>(row, 1));
  H5Dataset value = g.create_extendable("value", type, inner, rows, deflate);
  if (!units.empty()) value.set_units(units);
  g.create_extendable("step", H5Group::ElementType::kInt64, {}, 256);
  g.create_extendable("time", H5Group::ElementType::kDouble, {}, 256).set_units("s");
  return g;
}

void ResultWriter::append_time(H5Group& g, std::int64_t step, double time_s) {
  g.open_dataset("step").append(std::span<const std::int64_t>(&step, 1), 1);
  g.open_dataset("time").append(std::span<const double>(&time_s, 1), 1);
}

void ResultWriter::append_snapshot(std::int64_t step, double time_s, const ParticleStore& p) {
  if (done_) misuse("append_snapshot after finish/fail");
  const auto n = static_cast<std::int64_t>(p.size());
  if (particle_count_ >= 0 && n != particle_count_) {
    misuse("snapshot of " + std::to_string(n) + " particles after snapshots of " +
           std::to_string(particle_count_));
  }
  particle_count_ = n;
  const hsize_t N = p.size();
  const int z = header_.deflate_level;
  using T = H5Group::ElementType;
  auto vec = [&](const char* name, const std::vector<Vec3>& v, const char* units) {
    if (v.size() != N)
      misuse(std::string(name) + " has " + std::to_string(v.size()) + " entries for " +
             std::to_string(N) + " particles");
    H5Group g = series(std::string("particles/carriers/") + name, T::kDouble, {N, 3}, units, z);
    g.open_dataset("value").append(flat(v), 1);
    append_time(g, step, time_s);
  };
  vec("position", p.position, "m");
  if (header_.content.velocity || file().contains("particles/carriers/velocity")) {
    vec("velocity", p.velocity, "m s-1");
  }
  if (header_.content.angular_velocity || file().contains("particles/carriers/angular_velocity")) {
    vec("angular_velocity", p.angular_velocity, "rad s-1");
  }
  if (header_.content.magnetic_moment || file().contains("particles/carriers/magnetic_moment")) {
    vec("magnetic_moment", p.magnetic_moment, "A m2");
  }
  if (header_.content.force || file().contains("particles/carriers/force")) {
    vec("force", p.force, "N");
  }
  if (p.radius.size() != N || p.id.size() != N) misuse("radius or id arrays of the wrong size");
  H5Group r = series("particles/carriers/radius", T::kDouble, {N}, "m", z);
  r.open_dataset("value").append(p.radius, 1);
  append_time(r, step, time_s);
  H5Group id = series("particles/carriers/id", T::kInt64, {N}, "", z);
  id.open_dataset("value").append(p.id, 1);
  append_time(id, step, time_s);
}

void ResultWriter::append_scalar(const std::string& name, std::int64_t step, double time_s,
                                 double value, const std::string& units) {
  if (done_) misuse("append_scalar after finish/fail");
  H5Group g = series("observables/" + name, H5Group::ElementType::kDouble, {}, units, 0);
  g.open_dataset("value").append(std::span<const double>(&value, 1), 1);
  append_time(g, step, time_s);
}

void ResultWriter::append_vector(const std::string& name, std::int64_t step, double time_s,
                                 std::span<const double> values, const std::string& units) {
  if (done_) misuse("append_vector after finish/fail");
  H5Group g =
      series("observables/" + name, H5Group::ElementType::kDouble, {values.size()}, units, 0);
  g.open_dataset("value").append(values, 1);  // throws when the length changed
  append_time(g, step, time_s);
}

void ResultWriter::append_potential(std::int64_t step, double time_s, const Grid2DInfo& grid,
                                    std::span<const double> potential_V) {
  if (done_) misuse("append_potential after finish/fail");
  const bool first = !file().contains("fields/potential");
  H5Group g = series("fields/potential", H5Group::ElementType::kDouble,
                     {static_cast<hsize_t>(grid.ny), static_cast<hsize_t>(grid.nx)}, "V",
                     header_.deflate_level);
  if (first) {
    g.set_attribute("nx", grid.nx);
    g.set_attribute("ny", grid.ny);
    g.set_attribute("x_min_m", grid.x_min_m);
    g.set_attribute("y_min_m", grid.y_min_m);
    g.set_attribute("dx_m", grid.dx_m);
    g.set_attribute("dy_m", grid.dy_m);
  } else if (g.attribute_int64("nx") != grid.nx || g.attribute_int64("ny") != grid.ny ||
             g.attribute_double("x_min_m") != grid.x_min_m ||
             g.attribute_double("y_min_m") != grid.y_min_m ||
             g.attribute_double("dx_m") != grid.dx_m || g.attribute_double("dy_m") != grid.dy_m) {
    misuse("the potential grid changed between snapshots");
  }
  g.open_dataset("value").append(potential_V, 1);
  append_time(g, step, time_s);
}

H5Group ResultWriter::fields() { return file().require_group("fields"); }

namespace {
// Attributes from a flat JSON object; nested values are stored as JSON text.
void json_attributes(H5Object& obj, const nlohmann::json& j) {
  for (const auto& [key, v] : j.items()) {
    if (v.is_number_integer()) {
      obj.set_attribute(key, v.get<std::int64_t>());
    } else if (v.is_number()) {
      obj.set_attribute(key, v.get<double>());
    } else if (v.is_boolean()) {
      obj.set_attribute(key, std::int64_t{v.get<bool>() ? 1 : 0});
    } else if (v.is_string()) {
      obj.set_attribute(key, v.get<std::string>());
    } else {
      obj.set_attribute(key, v.dump());
    }
  }
}
}  // namespace

void ResultWriter::write_engine(const nlohmann::json& settings, const nlohmann::json& timings_s) {
  if (done_) misuse("write_engine after finish/fail");
  H5Group e = file().require_group("engine");
  if (e.contains("settings_json")) e.remove("settings_json");
  e.write_string("settings_json", settings.dump()).set_attribute("format", "json");
  e.set_attribute("version", header_.creator_version);
  H5Group t = e.require_group("timings");
  t.set_attribute("units", "s");
  json_attributes(t, timings_s);
}

void ResultWriter::write_checkpoint(const Checkpoint& c) {
  if (done_) misuse("write_checkpoint after finish/fail");
  H5File& f = file();
  magbrush::write_checkpoint(f, c);
  f.flush();
  copy_atomically(atomic_->temp_path(), resume_path(result_path_));
}

void ResultWriter::cut_series_after(std::int64_t step) {
  H5File& f = file();
  std::vector<std::string> paths;
  find_series(f, paths, "");
  for (const std::string& path : paths) {
    H5Group g = f.open_group(path);
    const std::vector<std::int64_t> steps = g.read_int64s("step");
    // The resumed run starts at `step` and writes its rows again (those of `step` included).
    hsize_t keep = 0;
    while (keep < steps.size() && steps[keep] < step) ++keep;
    for (const char* name : {"value", "step", "time"}) g.open_dataset(name).resize_rows(keep);
  }
}

void ResultWriter::finish(const nlohmann::json& summary) {
  if (done_) misuse("finish called twice or after fail");
  if (!summary.is_object()) misuse("the summary must be a JSON object");
  H5File& f = file();
  H5Group s = f.require_group("parameters/summary");
  json_attributes(s, summary);
  H5Group params = f.open_group("parameters");
  if (params.contains("summary_json")) params.remove("summary_json");
  params.write_string("summary_json", summary.dump()).set_attribute("format", "json");
  set_status("complete");
  const std::string xdmf =
      header_.write_xdmf ? result_xdmf(f, fs::path(result_path_).filename().string()) : "";
  atomic_->commit();
  done_ = true;
  std::error_code ec;
  fs::remove(resume_path(result_path_), ec);
  if (!header_.write_xdmf) return;
  try {
    write_text_atomically(xdmf_path(result_path_), xdmf);
  } catch (const Error&) {
    // A result without its sidecar is not what finish() promises: the run fails as a whole.
    std::error_code ec;
    fs::remove(result_path_, ec);
    xdmf_failed_ = true;
    throw;
  }
}

void ResultWriter::fail(const Error& error) {
  if (xdmf_failed_) return;  // finish() threw after the rename and removed the result
  if (done_) misuse("fail after finish/fail");
  done_ = true;
  std::error_code ec;
  fs::remove(resume_path(result_path_), ec);  // a failed run is not resumed
  // A full disk has no room for the record, and what HDF5 could not write is lost: the partial
  // file would mislead, so it goes. So does one whose record cannot be written for any reason.
  if (is_no_space_left(error)) {
    atomic_->abandon();
    return;
  }
  try {
    H5File& f = file();
    set_status("failed");
    f.set_attribute("magbrush_error_code", code_name(error.code()));
    f.set_attribute("magbrush_error_message", std::string(error.what()));
    f.set_attribute("magbrush_error_step", error.where().step);
    atomic_->commit_to(failed_path(result_path_));
  } catch (const Error&) {
    atomic_->abandon();
  }
}

void ResultWriter::discard() {
  if (done_) misuse("discard after finish/fail");
  done_ = true;
  std::error_code ec;
  fs::remove(resume_path(result_path_), ec);
  atomic_->abandon();
}

bool ResultWriter::suspend() {
  if (done_) misuse("suspend after finish/fail");
  done_ = true;
  bool resumable = false;
  try {
    resumable = has_checkpoint(file());
  } catch (const Error&) {
  }
  if (!resumable) {
    atomic_->abandon();
    return false;
  }
  return atomic_->keep_partial();
}

}  // namespace magbrush
