// Text files written whole or not at all: result sidecars, charts, study reports.
//
// A separate header from result_writer.h so that code which also includes cpp-httplib (whose
// <resolv.h> defines the macro `_res`, which breaks Eigen's headers when they come after it)
// can write files without pulling in Eigen.
#pragma once

#include <string>

namespace magbrush {

// Writes `text` to `path` through `<path>.tmp-<pid>` and a rename: nothing half-written ever
// appears at `path`. Error(kIo), saying so when the file system is full; the temporary file
// is removed.
void write_text_atomically(const std::string& path, const std::string& text);

}  // namespace magbrush
