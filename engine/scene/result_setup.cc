#include "scene/result_setup.h"

#include "core/build_info.h"
#include "io/field_grid_writer.h"
#include "scene/scene_builder.h"

namespace magbrush {

ResultHeader result_header(const JobSpec& spec, const nlohmann::json& canonical_spec,
                           const Simulation& sim) {
  ResultHeader header;
  header.creator_version = version();
  header.creator_git_revision = git_revision();
  header.box = sim.box();
  header.content.velocity = spec.outputs.snapshot_fields.velocity;
  header.content.angular_velocity = spec.outputs.snapshot_fields.angular_velocity;
  header.content.magnetic_moment = spec.outputs.snapshot_fields.magnetic_moment;
  header.content.force = spec.outputs.snapshot_fields.force;
  header.deflate_level = static_cast<int>(spec.outputs.deflate_level);
  header.canonical_spec = canonical_spec;
  header.write_xdmf = spec.outputs.xdmf;
  return header;
}

void write_field_map(const JobSpec& spec, ResultWriter& writer) {
  const SpecFieldMap map = spec_field_map(spec);
  H5Group magnetic = writer.fields().create_group("magnetic");
  write_sampled_field(magnetic, map.field, map.magnets, spec.magnets.counter_magnet.installed,
                      to_json(spec.magnets).dump());
}

}  // namespace magbrush
