// `magbrush validate SPEC.json`: checks a job spec and prints its canonical form (every default
// filled in). An invalid spec prints the error with its JSON pointer and exits with status 2.
// `--schema` prints the JSON Schema and `--reference` the Markdown field reference, both
// generated from the parser's field tables (schemas/job.schema.json and docs/spec.md hold them).
// An auto-fidelity spec (/fidelity/mode "auto") also prints the rule's choices, each with its
// reason, as a "fidelity:" block on standard error.
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>

#include "core/error.h"
#include "jobs/fidelity.h"
#include "jobs/job_spec.h"
#include "jobs/json_input.h"
#include "server/cli/command_registry.h"

namespace magbrush {
namespace {

struct ValidateOptions {
  std::string spec_path;
  bool schema = false;
  bool reference = false;
};

void run_validate(const ValidateOptions& o) {
  if (o.schema) {
    std::cout << job_spec_schema().dump(2) << "\n";
    return;
  }
  if (o.reference) {
    std::cout << job_spec_reference_markdown();
    return;
  }
  if (o.spec_path.empty()) {
    throw Error(Code::kInvalidInput, "validate needs a SPEC.json (or --schema / --reference)");
  }
  const nlohmann::json spec = read_json_file(o.spec_path);
  const nlohmann::json canonical = canonical_job_spec(spec);
  std::cout << dump_json(canonical, 2) << "\n";
  // Auto fidelity: the rule's choices and why, after the canonical spec (which holds them) on
  // standard error, so that standard output stays the canonical JSON.
  const JobSpec parsed = parse_job_spec(canonical);
  if (parsed.fidelity.mode == FidelityMode::kAuto) {
    FidelityRecord record;
    resolve_fidelity(parsed, &record);
    std::cerr << record.text();
  }
}

CommandRegistrar reg("validate", [](cli::App& app) {
  auto opts = std::make_shared<ValidateOptions>();
  cli::App* c = app.add_subcommand(
      "validate",
      "Check a job spec and print its canonical form; exit status 2 when it is invalid");
  c->add_option("spec", opts->spec_path, "job spec JSON file ('-' reads standard input)");
  c->add_flag("--schema", opts->schema, "print the JSON Schema of job specs");
  c->add_flag("--reference", opts->reference, "print the field reference (Markdown)");
  c->callback([opts] { run_validate(*opts); });
});

}  // namespace
}  // namespace magbrush
