// The Slurm array script of `magbrush slurm submit`: deploy/slurm/magbrush-workers.sbatch,
// compiled into the executable (server/CMakeLists.txt, slurm_template.cc.in) so that the
// command needs no file beside the binary.
#pragma once

#include <string_view>

namespace magbrush {

// The template's text, with its {{NAME}} placeholders.
std::string_view slurm_workers_template();

}  // namespace magbrush
