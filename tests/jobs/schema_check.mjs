// Checks schemas/sweep.schema.json (with job.schema.json, which it refers to) with ajv, a real JSON
// Schema 2020-12 validator, against the same corpus the C++ parser test reads
// (sweep_corpus_test.cc): valid/ and parser_only/ must pass the schema, invalid/ must fail
// it; the sweep examples (with those of examples/paper/) must pass, and their bases the job
// schema; and job.schema.json against the job-spec corpus (tests/jobs/spec_corpus, read by
// job_spec_test.cc). Run by scripts/test:
//   node tests/jobs/schema_check.mjs
import { readFileSync, readdirSync } from "node:fs";
import { join, dirname } from "node:path";
import { fileURLToPath } from "node:url";
import { createRequire } from "node:module";

const root = join(dirname(fileURLToPath(import.meta.url)), "..", "..");
const require = createRequire(join(root, "package.json"));
const Ajv2020 = require("ajv/dist/2020").default;

const load = (p) => JSON.parse(readFileSync(p, "utf8"));
// strictRequired off: oneOf branches name properties declared one level up, as intended.
// The sweep schema refers to the job schema by its $id (the base is a job spec).
const ajv = new Ajv2020({ allErrors: true, strict: true, strictRequired: false });
const jobPath = join(root, "schemas/job.schema.json");
const job = new Ajv2020({ allErrors: true, strict: false }).compile(load(jobPath));
ajv.addSchema(load(jobPath));
const sweep = ajv.compile(load(join(root, "schemas/sweep.schema.json")));
const study = ajv.compile(load(join(root, "schemas/study.schema.json")));

let failures = 0, checks = 0;
const expect = (ok, what) => {
  checks++;
  if (!ok) {
    failures++;
    console.error("FAIL " + what);
  }
};

const corpus = join(root, "tests/jobs/sweep_corpus");
for (const [dir, shouldPass] of [["valid", true], ["parser_only", true], ["invalid", false]]) {
  for (const f of readdirSync(join(corpus, dir)).sort()) {
    const ok = sweep(load(join(corpus, dir, f)));
    expect(ok === shouldPass, `${dir}/${f}: schema ${ok ? "accepted" : "refused"} it` +
      (ok ? "" : " " + ajv.errorsText(sweep.errors)));
  }
}
const examples = join(root, "schemas/examples");
for (const f of readdirSync(examples).sort()) {
  if (!f.endsWith(".json")) continue;  // paper/ below
  const spec = load(join(examples, f));
  if (f.startsWith("study-")) {
    expect(study(spec), `examples/${f}: study schema: ${ajv.errorsText(study.errors)}`);
    if (typeof spec.base === "object") {
      expect(job(spec.base), `examples/${f} base: job schema: ${JSON.stringify(job.errors)}`);
    }
  } else if (f.endsWith("-sweep.json")) {
    expect(sweep(spec), `examples/${f}: ${ajv.errorsText(sweep.errors)}`);
    expect(job(spec.base), `examples/${f} base: job schema: ${JSON.stringify(job.errors)}`);
  } else {
    expect(job(spec), `examples/${f}: job schema: ${JSON.stringify(job.errors)}`);
  }
}
// The paper's studies (schemas/examples/paper/, scripts/validate): every file a sweep, but the
// stand-in scenes scene-*.json, which are job specs merged over the sweeps' bases, and the
// method studies study-*.json (Table I at both fidelities).
const paper = join(examples, "paper");
const paperFiles = readdirSync(paper).filter((f) => f.endsWith(".json")).sort();
expect(paperFiles.length >= 8, `examples/paper: ${paperFiles.length} specs, expected 8 or more`);
for (const f of paperFiles) {
  const spec = load(join(paper, f));
  if (f.startsWith("scene-")) {
    expect(job(spec), `examples/paper/${f}: job schema: ${JSON.stringify(job.errors)}`);
    continue;
  }
  if (f.startsWith("study-")) {
    expect(study(spec), `examples/paper/${f}: study schema: ${ajv.errorsText(study.errors)}`);
    expect(job(spec.base), `examples/paper/${f} base: job schema: ${JSON.stringify(job.errors)}`);
    continue;
  }
  expect(sweep(spec), `examples/paper/${f}: ${ajv.errorsText(sweep.errors)}`);
  expect(job(spec.base), `examples/paper/${f} base: job schema: ${JSON.stringify(job.errors)}`);
}
// The job-spec corpus of the C++ parser test (job_spec_test.cc): valid/ passes the job schema;
// invalid/ fails it exactly when its "schema_rejects" says so.
const specCorpus = join(root, "tests/jobs/spec_corpus");
for (const f of readdirSync(join(specCorpus, "valid")).sort()) {
  expect(job(load(join(specCorpus, "valid", f))),
    `spec_corpus/valid/${f}: job schema: ${JSON.stringify(job.errors)}`);
}
for (const f of readdirSync(join(specCorpus, "invalid")).sort()) {
  const w = load(join(specCorpus, "invalid", f));
  const ok = job(w.spec);
  expect(ok === !w.schema_rejects, `spec_corpus/invalid/${f}: job schema ${ok ? "accepted" : "refused"} it`);
}
JSON.parse(readFileSync(join(root, "schemas/openapi.json"), "utf8"));
// A sweep whose base is not a valid job spec is refused by the sweep schema itself.
const badBase = { base: { carriers: { count: -5 } }, axes: [{ pointer: "/run/seed", values: [1, 2] }] };
expect(!sweep(badBase), "a sweep with an invalid base passed the sweep schema");
// Study specs the study schema refuses as the parser does (study_spec_test.cc has the rest).
for (const bad of [{}, { base: "small.json", seeds: [1] }, { base: "small.json", sweeps: { dt: [1e-8] } },
  { base: "small.json", reference: { solver: "gauss" } }]) {
  expect(!study(bad), "the study schema accepted " + JSON.stringify(bad));
}
console.log(`schema checks: ${checks - failures} of ${checks} passed`);
process.exit(failures ? 1 : 0);
