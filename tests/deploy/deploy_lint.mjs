// Lints the deployment files of deploy/ (docs/deploy.md, "What is checked here"). Docker,
// podman, Kubernetes and a booted systemd do not run on the test machine, so this checks what
// can be checked without them, and fails on real mistakes:
//   systemd   `systemd-analyze verify` on each unit (a copy whose ExecStart is the built binary,
//             since verify needs it to exist; a template as its instance @1), failing on any
//             warning too (an unknown key or a bad value is only a warning there);
//             `systemd-analyze security --offline` under an exposure threshold; the User= is
//             the one the sysusers.d file creates; every ExecStart flag is in `magbrush CMD
//             --help`.
//   container deploy/Containerfile: both stages on debian:12; every COPY source exists in the
//             repository; COPY --from names a stage; the build stage installs the -dev packages
//             of scripts/setup that the build needs; the runtime stage installs the package of
//             every shared library the binary needs (readelf NEEDED -> dpkg -S), unless Debian
//             marks it required; a non-root USER, a VOLUME, EXPOSE = the CMD's --port,
//             HEALTHCHECK on /healthz at that port; the ENTRYPOINT/CMD flags exist.
//   k8s       deploy/k8s/*.yaml parsed (yaml, duplicate keys are errors) and every document
//             validated against the Kubernetes OpenAPI schema (kubernetes-models: its
//             ajv-compiled validators), plus unknown fields: a field the schema's validator
//             never looks at is not in the schema (a typo kubectl would refuse); then the
//             references the schema cannot see: selectors match the pod labels, ports and
//             probes name a container port, volumes and claims exist, the Deployment is 1
//             replica with Recreate, the workers reach the Service, the args flags exist.
// Run by scripts/test after the build:   node tests/deploy/deploy_lint.mjs [build/magbrush]
import { execFileSync, spawnSync } from "node:child_process";
import { existsSync, mkdtempSync, readFileSync, readdirSync, rmSync, writeFileSync } from "node:fs";
import { createRequire } from "node:module";
import { tmpdir } from "node:os";
import { dirname, join, resolve } from "node:path";
import { fileURLToPath } from "node:url";

const root = join(dirname(fileURLToPath(import.meta.url)), "..", "..");
const require = createRequire(join(root, "package.json"));
const YAML = require("yaml");
const deploy = process.env.MAGBRUSH_DEPLOY_DIR
  ? resolve(process.env.MAGBRUSH_DEPLOY_DIR)  // a copy to lint (tests of the lint itself)
  : join(root, "deploy");
const binary = resolve(process.argv[2] ?? join(root, "build", "magbrush"));

let failures = 0, checks = 0;
const check = (ok, what) => {
  checks++;
  if (!ok) {
    failures++;
    console.log(`FAIL ${what}`);
  }
  return ok;
};

if (!existsSync(binary)) {
  console.log(`FAIL ${binary} does not exist: build magbrush first (scripts/build)`);
  process.exit(1);
}

// ---- the command line: flags of `magbrush SUB --help` ----
const helpFlags = new Map();
function flagsOf(sub) {
  if (!helpFlags.has(sub)) {
    const r = spawnSync(binary, [sub, "--help"], { encoding: "utf8" });
    const flags = new Set();
    if (r.status === 0) for (const m of r.stdout.matchAll(/^\s+(?:-\w,)?(--[a-z0-9-]+)/gm)) flags.add(m[1]);
    helpFlags.set(sub, r.status === 0 ? flags : null);
  }
  return helpFlags.get(sub);
}
// args: the words after the binary ([subcommand, --flag, value, ...]).
function checkArgs(args, where) {
  const sub = args[0];
  const flags = flagsOf(sub);
  if (!check(flags !== null, `${where}: "magbrush ${sub}" is not a command`)) return;
  for (const a of args.slice(1)) {
    if (!a.startsWith("--")) continue;
    const name = a.split("=")[0];
    check(flags.has(name), `${where}: magbrush ${sub} has no flag ${name}`);
  }
}
const flagValue = (args, flag) => {
  const i = args.indexOf(flag);
  return i >= 0 ? args[i + 1] : undefined;
};

// ---- systemd ----
function lintSystemd() {
  const dir = join(deploy, "systemd");
  const units = readdirSync(dir).filter((f) => f.endsWith(".service"));
  check(units.length >= 2, `deploy/systemd has the server and the worker unit (found ${units})`);
  const sysusers = readFileSync(join(dir, "magbrush.sysusers.conf"), "utf8");
  const users = new Set([...sysusers.matchAll(/^u\s+(\S+)/gm)].map((m) => m[1]));
  const tmp = mkdtempSync(join(tmpdir(), "magbrush-units-"));
  try {
    for (const unit of units) {
      const text = readFileSync(join(dir, unit), "utf8");
      writeFileSync(join(tmp, unit), text.replaceAll("/usr/local/bin/magbrush", binary));
      const name = unit.endsWith("@.service") ? unit.replace("@.service", "@1.service") : unit;
      const v = spawnSync("systemd-analyze", ["verify", "--man=no", join(tmp, name)], {
        encoding: "utf8",
      });
      if (v.error) {
        check(false, `systemd-analyze not found (${v.error.message}): scripts/setup installs systemd`);
        return;
      }
      const said = (v.stdout + v.stderr).trim();
      check(v.status === 0 && said === "", `systemd-analyze verify ${unit}: ${said || "exit " + v.status}`);
      // Exposure 0 (locked down) .. 10 (unprotected), the threshold in tenths (25: 2.5); the
      // units are at 1.8-2.0, a unit without the hardening lines at 9.
      const s = spawnSync("systemd-analyze",
        ["security", "--offline=yes", "--threshold=25", "--no-pager", join(tmp, name)],
        { encoding: "utf8" });
      const level = /Overall exposure level for \S+: ([\d.]+)/.exec(s.stdout);
      check(s.status === 0, `systemd-analyze security ${unit}: exposure ${level?.[1]} over 2.5`);
      if (level) console.log(`  ${unit}: verify ok, exposure level ${level[1]}`);
      const user = /^User=(\S+)/m.exec(text)?.[1];
      check(user && users.has(user), `${unit}: User=${user} is created by magbrush.sysusers.conf`);
      check(/^StateDirectory=magbrush(\/\S+)?$/m.test(text), `${unit}: StateDirectory=magbrush...`);
      for (const key of ["ProtectSystem=strict", "ProtectHome=yes", "PrivateTmp=yes",
        "NoNewPrivileges=yes", "After=network-online.target"]) {
        check(new RegExp(`^${key}`, "m").test(text), `${unit}: ${key}`);
      }
      const exec = /^ExecStart=((?:[^\n]*\\\n)*[^\n]*)/m.exec(text)?.[1].replace(/\\\n/g, " ");
      const words = exec ? exec.trim().split(/\s+/) : [];
      if (check(words[0] === "/usr/local/bin/magbrush", `${unit}: ExecStart runs /usr/local/bin/magbrush`))
        checkArgs(words.slice(1), `${unit} ExecStart`);
    }
  } finally {
    rmSync(tmp, { recursive: true, force: true });
  }
}

// ---- Containerfile ----
function containerInstructions(text) {
  const out = [];
  let cur = "";
  for (const line of text.split("\n")) {
    if (!cur && /^\s*(#|$)/.test(line)) continue;
    if (/^\s*#/.test(line)) continue;  // comment lines inside a continued instruction
    cur += (cur ? " " : "") + line.replace(/\\\s*$/, "").trim();
    if (!/\\\s*$/.test(line)) {
      const m = /^(\w+)\s+(.*)$/.exec(cur);
      if (m) out.push({ op: m[1].toUpperCase(), arg: m[2] });
      cur = "";
    }
  }
  return out;
}
const aptPackages = (run) => {
  const m = /apt-get install ([^&;]*)/.exec(run);
  return m ? m[1].split(/\s+/).filter((w) => w && !w.startsWith("-")) : [];
};
function setupPackages() {
  const text = readFileSync(join(root, "scripts", "setup"), "utf8");
  const body = /packages=\(([\s\S]*?)\n\)/.exec(text)[1];
  return body.split("\n").map((l) => l.replace(/#.*/, "")).join(" ").split(/\s+/).filter(Boolean);
}
function lintContainerfile() {
  const file = join(deploy, "Containerfile");
  const ins = containerInstructions(readFileSync(file, "utf8"));
  const stages = [];
  for (const i of ins) {
    if (i.op === "FROM") {
      const m = /^(\S+)(?:\s+AS\s+(\S+))?$/i.exec(i.arg);
      stages.push({ image: m[1], name: m[2], ins: [] });
      check(m[1] === "debian:12", `Containerfile: FROM ${m[1]} (every stage on debian:12)`);
    } else if (check(stages.length > 0, `Containerfile: ${i.op} before FROM`)) {
      stages.at(-1).ins.push(i);
    }
  }
  if (!check(stages.length >= 2, "Containerfile: a build and a runtime stage")) return;
  const names = new Set(stages.map((s) => s.name).filter(Boolean));
  for (const s of stages) {
    for (const i of s.ins.filter((x) => x.op === "COPY" || x.op === "ADD")) {
      const words = i.arg.split(/\s+/);
      const from = words.find((w) => w.startsWith("--from="))?.slice(7);
      const paths = words.filter((w) => !w.startsWith("--"));
      const sources = paths.slice(0, -1);
      check(sources.length > 0, `Containerfile: ${i.op} ${i.arg} has a source and a destination`);
      if (from) {
        check(names.has(from), `Containerfile: COPY --from=${from} names a stage`);
      } else {
        for (const src of sources)
          check(existsSync(join(root, src)), `Containerfile: COPY source ${src} exists in the repository`);
      }
    }
  }
  const build = stages[0], runtime = stages.at(-1);
  const runs = (s) => s.ins.filter((i) => i.op === "RUN").map((i) => i.arg).join(" && ");
  // The -dev packages and tools of scripts/setup the build needs (not the test-only ones).
  const testOnly = new Set(["git", "libgtest-dev", "sqlite3", "hdf5-tools", "curl", "python3",
    "clang-format", "clang", "libclang-rt-14-dev", "chromium", "fonts-dejavu-core", "systemd",
    "slurm-wlm", "munge"]);
  const buildPkgs = new Set(aptPackages(runs(build)));
  for (const p of setupPackages().filter((p) => !testOnly.has(p)))
    check(buildPkgs.has(p), `Containerfile build stage installs ${p} (scripts/setup has it)`);
  check(/cmake --build \S+ .*--target magbrush/.test(runs(build)), "Containerfile: the build stage builds magbrush");
  check(/-DCMAKE_BUILD_TYPE=Release/.test(runs(build)), "Containerfile: a Release build");
  // Every shared library the binary loads comes from a package the runtime stage installs,
  // or one every debian:12 image has: an Essential package or a direct dependency of one
  // (libc6 through libc-bin, libgcc-s1 through libc6).
  const runtimePkgs = new Set(aptPackages(runs(runtime)));
  const inBase = new Set();
  for (const line of execFileSync("dpkg-query",
    ["-W", "-f=${Package} ${Essential} ${Pre-Depends}, ${Depends}\\n"], { encoding: "utf8" }).split("\n")) {
    const [pkg, essential, ...deps] = line.split(" ");
    if (essential !== "yes") continue;
    inBase.add(pkg);
    for (const d of deps.join(" ").split(/[,|]/)) if (d.trim()) inBase.add(d.trim().split(/[\s:(]/)[0]);
  }
  const needed = [...execFileSync("readelf", ["-d", binary], { encoding: "utf8" })
    .matchAll(/\(NEEDED\)\s+Shared library: \[(\S+)\]/g)].map((m) => m[1]);
  const ldd = execFileSync("ldd", [binary], { encoding: "utf8" });
  for (const lib of needed) {
    const path = new RegExp(`^\\s*${lib.replace(/[.+]/g, "\\$&")} => (\\S+)`, "m").exec(ldd)?.[1];
    if (!check(path, `Containerfile: ${lib} resolves on this machine (ldd)`)) continue;
    const real = execFileSync("readlink", ["-f", path], { encoding: "utf8" }).trim();
    // Debian 12 merged /lib into /usr/lib, but dpkg still records some files under /lib.
    let owner = spawnSync("dpkg", ["-S", real], { encoding: "utf8" });
    if (owner.status !== 0 && real.startsWith("/usr/lib/"))
      owner = spawnSync("dpkg", ["-S", real.slice(4)], { encoding: "utf8" });
    const pkg = owner.stdout.split(":")[0];
    if (!check(owner.status === 0 && pkg, `Containerfile: ${real} belongs to a Debian package`)) continue;
    check(runtimePkgs.has(pkg) || inBase.has(pkg),
      `Containerfile runtime stage installs ${pkg} (for ${lib}; not in the base image)`);
  }
  const last = (op) => runtime.ins.filter((i) => i.op === op).at(-1)?.arg;
  const user = last("USER");
  check(user && user !== "root" && user !== "0", `Containerfile: a non-root USER (got ${user})`);
  check(last("VOLUME"), "Containerfile: a VOLUME for the data");
  const jsonArgs = (a) => { try { return JSON.parse(a); } catch { return null; } };
  const entry = jsonArgs(last("ENTRYPOINT") ?? "[]"), cmd = jsonArgs(last("CMD") ?? "[]");
  if (check(entry && cmd, "Containerfile: ENTRYPOINT and CMD in exec (JSON) form")) {
    check(entry[0] === "/usr/local/bin/magbrush", "Containerfile: ENTRYPOINT is the magbrush binary");
    checkArgs(cmd, "Containerfile CMD");
    const port = flagValue(cmd, "--port");
    check(last("EXPOSE") === port, `Containerfile: EXPOSE ${last("EXPOSE")} = the CMD's --port ${port}`);
    const hc = last("HEALTHCHECK") ?? "";
    check(hc.includes(`127.0.0.1:${port}/healthz`), "Containerfile: HEALTHCHECK on /healthz at the port");
  }
  console.log(`  Containerfile: ${stages.length} stages, ${needed.length} shared libraries checked`);
}

// ---- Kubernetes ----
const models = {
  "v1/PersistentVolumeClaim": "kubernetes-models/v1/PersistentVolumeClaim",
  "v1/Service": "kubernetes-models/v1/Service",
  "v1/Secret": "kubernetes-models/v1/Secret",
  "v1/ConfigMap": "kubernetes-models/v1/ConfigMap",
  "apps/v1/Deployment": "kubernetes-models/apps/v1/Deployment",
  "batch/v1/Job": "kubernetes-models/batch/v1/Job",
};
// Wraps an object tree in proxies that record which keys the validator reads at each path and
// which objects it enumerates (maps such as labels: any key is allowed there).
function track(value, path, seen) {
  if (value === null || typeof value !== "object") return value;
  const node = { read: new Set(), listed: false, keys: Object.keys(value) };
  seen.set(path, node);
  return new Proxy(value, {
    get(t, k, r) {
      const v = Reflect.get(t, k, r);
      if (typeof k !== "string") return v;
      node.read.add(k);
      return Object.hasOwn(t, k) ? track(v, `${path}/${k}`, seen) : v;
    },
    has(t, k) {
      if (typeof k === "string") node.read.add(k);
      return Reflect.has(t, k);
    },
    ownKeys(t) {
      node.listed = true;
      return Reflect.ownKeys(t);
    },
  });
}
function validateK8s(obj, where) {
  const key = `${obj.apiVersion}/${obj.kind}`;
  if (!check(models[key], `${where}: ${key} is a kind this lint knows (${Object.keys(models)})`)) return;
  const Model = Object.values(require(models[key]))[0];
  const seen = new Map();
  try {
    Model.prototype.validate.call(track(obj, "", seen));
    check(true, "");
  } catch (e) {
    check(false, `${where}: Kubernetes schema: ${e.message}`);
    return;
  }
  for (const [path, node] of seen) {
    if (node.listed) continue;
    for (const k of node.keys)
      check(node.read.has(k), `${where}: ${path}/${k} is not a field of ${key} (Kubernetes schema)`);
  }
}
const subset = (sel, labels) =>
  Object.entries(sel ?? {}).every(([k, v]) => (labels ?? {})[k] === v) && Object.keys(sel ?? {}).length > 0;
function checkPod(pod, where, claims) {
  const vols = new Map((pod.spec.volumes ?? []).map((v) => [v.name, v]));
  for (const v of vols.values()) {
    if (v.persistentVolumeClaim)
      check(claims.has(v.persistentVolumeClaim.claimName),
        `${where}: volume ${v.name} claims ${v.persistentVolumeClaim.claimName}, a PVC of deploy/k8s`);
  }
  for (const c of pod.spec.containers) {
    const ports = new Map((c.ports ?? []).map((p) => [p.name, p.containerPort]));
    for (const m of c.volumeMounts ?? [])
      check(vols.has(m.name), `${where}: container ${c.name} mounts volume ${m.name}, which exists`);
    for (const probe of ["readinessProbe", "livenessProbe", "startupProbe"]) {
      const p = c[probe]?.httpGet;
      if (!p) continue;
      check(p.path === "/healthz", `${where}: ${probe} on /healthz`);
      check(typeof p.port === "number" ? [...ports.values()].includes(p.port) : ports.has(p.port),
        `${where}: ${probe} port ${p.port} is a container port`);
    }
    check(c.resources?.requests?.cpu && c.resources?.requests?.memory, `${where}: resource requests`);
    check(c.args?.length > 0, `${where}: container ${c.name} has args`);
    if (c.args) checkArgs(c.args, `${where} args`);
    const token = (c.env ?? []).find((e) => e.name === "MAGBRUSH_TOKEN");
    check(token?.valueFrom?.secretKeyRef?.name, `${where}: MAGBRUSH_TOKEN from a Secret`);
  }
  check(pod.spec.securityContext?.runAsNonRoot === true, `${where}: runAsNonRoot`);
}
function lintK8s() {
  const dir = join(deploy, "k8s");
  const docs = [];
  for (const f of readdirSync(dir).filter((f) => /\.ya?ml$/.test(f)).sort()) {
    for (const [i, d] of YAML.parseAllDocuments(readFileSync(join(dir, f), "utf8")).entries()) {
      const where = `k8s/${f}#${i}`;
      if (!check(d.errors.length === 0, `${where}: YAML: ${d.errors.map((e) => e.message).join("; ")}`)) continue;
      const obj = d.toJS();
      if (obj === null) continue;
      validateK8s(obj, `${where} ${obj.kind}/${obj.metadata?.name}`);
      docs.push({ obj, where: `${where} ${obj.kind}/${obj.metadata?.name}` });
    }
  }
  const of = (kind) => docs.filter((d) => d.obj.kind === kind);
  const claims = new Set(of("PersistentVolumeClaim").map((d) => d.obj.metadata.name));
  const deployments = of("Deployment"), services = of("Service"), jobs = of("Job");
  if (!check(deployments.length === 1 && services.length >= 1 && jobs.length === 1,
    "k8s: one Deployment (server), a Service and one Job (workers)")) return;
  const { obj: dep, where: dw } = deployments[0];
  check(dep.spec.replicas === 1, `${dw}: replicas 1 (SQLite has one writer)`);
  check(dep.spec.strategy?.type === "Recreate", `${dw}: strategy Recreate (never two servers on the database)`);
  check(subset(dep.spec.selector.matchLabels, dep.spec.template.metadata?.labels),
    `${dw}: selector matches the pod template's labels`);
  checkPod(dep.spec.template, dw, claims);
  const server = dep.spec.template.spec.containers[0];
  check(server.args[0] === "serve", `${dw}: the container runs magbrush serve`);
  const port = Number(flagValue(server.args, "--port"));
  check(server.ports?.some((p) => p.containerPort === port), `${dw}: containerPort = --port ${port}`);
  check(flagValue(server.args, "--host") === "0.0.0.0", `${dw}: --host 0.0.0.0 (the Service reaches the pod)`);
  const svc = services.find((s) => subset(s.obj.spec.selector, dep.spec.template.metadata.labels));
  if (!check(svc, "k8s: a Service selects the server's pods")) return;
  const sp = svc.obj.spec.ports[0];
  const target = sp.targetPort ?? sp.port;
  check(server.ports.some((p) => p.name === target || p.containerPort === target),
    `${svc.where}: targetPort ${target} is the server's port`);
  const { obj: job, where: jw } = jobs[0];
  check(job.spec.completionMode === "Indexed", `${jw}: completionMode Indexed`);
  check(job.spec.parallelism >= 1, `${jw}: parallelism set`);
  checkPod(job.spec.template, jw, claims);
  const worker = job.spec.template.spec.containers[0];
  check(worker.args[0] === "worker", `${jw}: the container runs magbrush worker`);
  const url = flagValue(worker.args, "--server") ??
    (worker.env ?? []).find((e) => e.name === "MAGBRUSH_SERVER")?.value;
  check(url === `http://${svc.obj.metadata.name}:${sp.port}`,
    `${jw}: the workers' server URL ${url} is the Service http://${svc.obj.metadata.name}:${sp.port}`);
  console.log(`  k8s: ${docs.length} documents validated against the Kubernetes schema`);
}

for (const [name, fn] of [["systemd", lintSystemd], ["Containerfile", lintContainerfile], ["k8s", lintK8s]]) {
  console.log(`-- ${name}`);
  fn();
}
console.log(`deploy lint: ${checks - failures} passed, ${failures} failed`);
process.exit(failures ? 1 : 0);
