// Version and git revision of this build (generated at build time by cmake/build_info.cmake).
#pragma once

namespace magbrush {
const char* version();
const char* git_revision();
}  // namespace magbrush
