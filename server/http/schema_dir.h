// Where the server finds schemas/ (job and sweep schemas, openapi.json).
#pragma once

#include <string>

namespace magbrush {

// flag if set; else $MAGBRUSH_SCHEMAS; else the first of <exe>/../schemas,
// <exe>/../share/magbrush/schemas, ./schemas holding openapi.json; else "schemas".
std::string find_schema_dir(const std::string& flag);

}  // namespace magbrush
