// The dashboard in a real browser (issue 13): a live `magbrush serve` on loopback with a real
// SQLite file and two local workers, a finished tiny sweep, a job that fails and one that is
// running; Debian's chromium driven headless by playwright-core (never a downloaded browser).
// Checks: every page loads without console errors; each chart has one point per job; the
// running job's progress advances between two loads and on the home page without a reload;
// the failed job shows its reason; a sweep named <script> shows as text; unknown ids give
// 404 pages and unknown metrics a message with 400; the tiny method study submitted with
// `magbrush study --submit` has its page (chart, table, failed row); every page passes
// html-validate. A
// screenshot of every page is kept under build/browser-test/screenshots/.
//
//   node tests/browser/dashboard_test.mjs            (after building build/magbrush)
//   MAGBRUSH_DOCS_SCREENSHOTS=docs/dashboard node tests/browser/dashboard_test.mjs
//     also writes the small screenshots of docs/dashboard.md there.
import { spawn, spawnSync } from "node:child_process";
import { mkdirSync, readFileSync, rmSync, writeFileSync } from "node:fs";
import { dirname, join } from "node:path";
import { createInterface } from "node:readline";
import { fileURLToPath } from "node:url";
import { createRequire } from "node:module";

const root = join(dirname(fileURLToPath(import.meta.url)), "..", "..");
const require = createRequire(join(root, "package.json"));
const { chromium } = require("playwright-core");
const { HtmlValidate } = require("html-validate");

const binary = process.env.MAGBRUSH_BINARY || join(root, "build", "magbrush");
const work = join(root, "build", "browser-test");
const shots = join(work, "screenshots");
const docsShots = process.env.MAGBRUSH_DOCS_SCREENSHOTS || "";
const started = Date.now();

let passed = 0, failed = 0;
function check(ok, what, detail = "") {
  if (ok) {
    passed++;
    console.log("ok   " + what);
  } else {
    failed++;
    console.log("FAIL " + what + (detail ? ": " + detail : ""));
  }
}

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
async function until(what, fn, timeoutMs) {
  const end = Date.now() + timeoutMs;
  for (;;) {
    const v = await fn();
    if (v) return v;
    if (Date.now() > end) throw new Error("timed out waiting for " + what);
    await sleep(250);
  }
}

// The small scene cut to a fraction of a millisecond (as the server tests' tiny spec).
function tinySpec(durationS) {
  const spec = JSON.parse(readFileSync(join(root, "schemas/examples/small.json"), "utf8"));
  spec.run.warmup_s = 1e-4;
  spec.run.duration_s = durationS;
  spec.outputs.snapshot_interval_s = 1e-4;
  spec.outputs.checkpoint_interval_s = 1e-4;
  return spec;
}

rmSync(work, { recursive: true, force: true });
mkdirSync(shots, { recursive: true });
if (docsShots) mkdirSync(docsShots, { recursive: true });

// The server: any free port, two local workers.
const serve = spawn(binary, ["serve", "--port", "0", "--workers", "2", "--db", join(work, "magbrush.db"),
  "--data", join(work, "data"), "--schemas", join(root, "schemas")], { stdio: ["ignore", "pipe", "pipe"] });
let serverLog = "";
serve.stderr.on("data", (d) => (serverLog += d));
const url = await new Promise((resolve, reject) => {
  const timer = setTimeout(() => reject(new Error("magbrush serve did not start")), 30000);
  createInterface({ input: serve.stdout }).on("line", (line) => {
    const m = line.match(/listening on (http:\/\/\S+)/);
    if (m) {
      clearTimeout(timer);
      resolve(m[1]);
    }
  });
  serve.on("exit", (code) => reject(new Error("magbrush serve exited with " + code + "\n" + serverLog)));
});
console.log("server at " + url);

const api = async (method, path, body) => {
  const r = await fetch(url + "/api/v1" + path, {
    method,
    headers: { "Content-Type": "application/json" },
    body: body === undefined ? undefined : JSON.stringify(body),
  });
  const json = await r.json();
  if (!r.ok) throw new Error(method + " " + path + ": " + r.status + " " + JSON.stringify(json));
  return json;
};

let browser;
try {
  // Jobs are claimed in id order: the sweep's three, the failing one, then the long one, which
  // runs while the last of the sweep finishes.
  const sweepSpec = JSON.parse(readFileSync(join(root, "schemas/examples/small-sweep.json"), "utf8"));
  sweepSpec.base = tinySpec(2e-4);
  sweepSpec.name = "<script>alert('x')</script> & tiny sweep";
  const sweep = await api("POST", "/sweeps", sweepSpec);
  const failing = tinySpec(2e-4);
  failing.run.dt_s = 2e-6;  // beyond the critical time step: the run is refused
  const failJob = await api("POST", "/jobs", failing);
  const longJob = await api("POST", "/jobs", tinySpec(0.05));
  // The tiny method study (schemas/examples/study-tiny.json) as one sweep: its jobs run after
  // the others; its page is checked while it runs and when it has finished.
  const submitted = spawnSync(binary, ["study", join(root, "schemas/examples/study-tiny.json"), "--submit",
    "--threads", "1", "--server", url], { encoding: "utf8" });
  const studyId = (submitted.stdout.match(/^study sweep (\d+):/) || [])[1];
  check(submitted.status === 0 && studyId, "magbrush study --submit prints the sweep id", submitted.stdout + submitted.stderr);

  await until("the sweep to finish", async () => (await api("GET", "/sweeps/" + sweep.id)).finished, 240000);
  await until("the failing job to fail", async () => (await api("GET", "/jobs/" + failJob.id)).state === "failed", 60000);
  await until("the long job to progress", async () => {
    const j = await api("GET", "/jobs/" + longJob.id);
    return j.state === "running" && j.progress > 0;
  }, 60000);
  const sweepJobs = (await api("GET", "/jobs?sweep=" + sweep.id)).jobs;
  const succeeded = sweepJobs.filter((j) => j.state === "succeeded").map((j) => j.id).sort();
  check(succeeded.length === 3, "the tiny sweep's three jobs succeeded", JSON.stringify(sweepJobs.map((j) => j.state)));
  console.log("setup took " + ((Date.now() - started) / 1000).toFixed(1) + " s");

  browser = await chromium.launch({
    executablePath: "/usr/bin/chromium",
    args: ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
      "--disable-component-update", "--disable-sync"],
  });
  const context = await browser.newContext({ viewport: { width: 1280, height: 900 } });
  const validator = new HtmlValidate({ extends: ["html-validate:recommended"] });

  // Loads `path`, checks the status, console and HTML, keeps a screenshot.
  async function visit(name, path, status = 200) {
    const page = await context.newPage();
    const errors = [];
    page.on("console", (m) => {
      // The browser logs the page's own 4xx status; that status is what is being tested.
      if (m.type() === "error" && !(status >= 400 && /status of 4\d\d/.test(m.text()))) errors.push(m.text());
    });
    page.on("pageerror", (e) => errors.push(e.message));
    const reply = await page.goto(url + path, { waitUntil: "load" });
    check(reply.status() === status, name + ": HTTP " + status, "got " + reply.status());
    check(errors.length === 0, name + ": no console errors", errors.join("; "));
    const html = await reply.text();
    const report = await validator.validateString(html, name + ".html");
    const messages = report.results.flatMap((r) => r.messages.map((m) => `${m.line}:${m.column} ${m.ruleId} ${m.message}`));
    check(report.valid, name + ": valid HTML (html-validate)", messages.slice(0, 5).join("; "));
    check((await page.locator("main").count()) === 1 && (await page.locator("main").innerText()).trim().length > 0,
      name + ": not a blank page");
    await page.screenshot({ path: join(shots, name + ".png"), fullPage: true });
    return page;
  }

  // Home: counts, workers, the running job's progress bar advancing without a reload.
  const home = await visit("home", "/");
  const barOf = (p, job) => p.locator(`#running tr[data-job="${job}"] progress`).getAttribute("value");
  const before = Number(await barOf(home, longJob.id));
  const after = await until("the home page to refresh the progress bar", async () => {
    const v = Number(await barOf(home, longJob.id));
    return v > before ? v : 0;
  }, 30000).catch(() => before);
  check(after > before, "home: the running job's progress advances without a reload", `${before} -> ${after}`);
  check((await home.locator("#sweeps a", { hasText: "sweep " + sweep.id }).count()) === 1, "home: the sweep is listed");
  check((await home.locator("#workers tbody tr").count()) === 2, "home: two workers alive");

  // Sweep: one point per job in every chart, the name as text, the summary table.
  const sw = await visit("sweep", "/sweeps/" + sweep.id);
  const charts = sw.locator("svg.chart");
  const nCharts = await charts.count();
  check(nCharts >= 5, "sweep: the paper's charts and the picked one are drawn", nCharts + " charts");
  for (let i = 0; i < nCharts; i++) {
    const jobs = (await charts.nth(i).locator("circle.pt").evaluateAll((cs) => cs.map((c) => Number(c.dataset.job)))).sort();
    const title = await charts.nth(i).locator("title").first().textContent();
    check(JSON.stringify(jobs) === JSON.stringify(succeeded), `sweep: chart "${title}" has one point per job`, JSON.stringify(jobs));
  }
  check((await sw.locator("h1").innerText()).includes("<script>alert('x')</script> & tiny sweep"),
    "sweep: a name with <script> shows as text");
  check((await sw.locator("script").count()) === 1, "sweep: no script from the spec on the page");
  check((await sw.locator("table.summary tbody tr").count()) === 3, "sweep: the summary table has a row per job");
  check((await sw.locator("#fig-nip-angle").count()) === 1 && (await sw.locator("#table1-shear").count()) === 1,
    "sweep: Fig. 10 and Table I charts are there");

  // Sorting by a column, the CSV link.
  const sorted = await visit("sweep-sorted", "/sweeps/" + sweep.id + "?sort=%2Fmagnets%2Fcounter_magnet%2Fangle_deg&order=desc");
  const angles = await sorted.locator("table.summary tbody tr td:nth-child(3)").allInnerTexts();
  check(JSON.stringify(angles.map(Number)) === JSON.stringify([5, 0, -5]), "sweep: sorted by angle, descending", angles.join(","));
  const csv = await fetch(url + (await sw.locator("a", { hasText: "CSV" }).getAttribute("href")));
  check(csv.ok && (await csv.text()).split("\r\n").filter(Boolean).length === 4, "sweep: the CSV link gives the table");

  // A picked chart, and a metric that does not exist.
  const picked = await visit("sweep-picked", "/sweeps/" + sweep.id + "?x=%2Fmagnets%2Fcounter_magnet%2Fangle_deg&y=steps_per_s");
  check((await picked.locator("#fig-picked circle.pt").count()) === 3, "sweep: a picked chart of steps_per_s has a point per job");
  const badMetric = await visit("sweep-bad-metric", "/sweeps/" + sweep.id + "?y=no_such_metric", 400);
  check((await badMetric.locator("#picked .error").innerText()).includes('no summary metric "no_such_metric"'),
    "sweep: an unknown metric is a clear message");
  const badAxis = await visit("sweep-bad-axis", "/sweeps/" + sweep.id + "?x=%3Cimg%20src%3Dx%3E", 400);
  check((await badAxis.locator("img").count()) === 0 && (await badAxis.locator("#picked .error").innerText()).includes("<img src=x>"),
    "sweep: an unknown axis named <img> is shown as text");

  // Jobs: succeeded, failed with its reason, running with advancing progress.
  const done = await visit("job-succeeded", "/jobs/" + succeeded[0]);
  check((await done.locator("table.job-summary").innerText()).includes("carriers_in_nip_mean"), "job: the summary is shown");
  check((await done.locator(`a[href="/api/v1/jobs/${succeeded[0]}/result"]`).count()) === 1, "job: the HDF5 download link");
  const images = done.locator("img.picture");
  await until("the job's pictures to be drawn", async () =>
    (await images.evaluateAll((is) => is.every((i) => i.complete))), 60000);
  const sizes = await images.evaluateAll((is) => is.map((i) => i.naturalWidth));
  check(sizes.length >= 2 && sizes.every((w) => w > 0), "job: the brush and the field map are drawn", JSON.stringify(sizes));
  check((await done.locator("svg.chart polyline.series").count()) === 2 && (await done.locator("svg.chart rect.window").count()) === 2,
    "job: the nip count and shear series with the statistics window");
  const series = await fetch(url + "/jobs/" + succeeded[0] + "/series.csv");
  const seriesRows = (await series.text()).split("\r\n").filter(Boolean);
  check(series.ok && seriesRows[0].startsWith("time_s,carriers_in_nip") && seriesRows.length > 5, "job: the series CSV", seriesRows[0]);
  const xdmf = await fetch(url + (await done.locator("a", { hasText: "XDMF" }).getAttribute("href")));
  const xdmfText = await xdmf.text();
  check(xdmf.ok && xdmfText.includes("<Xdmf") && xdmfText.includes(`job-${succeeded[0]}.h5:/particles/carriers/position`),
    "job: the XDMF sidecar names the HDF5 download", xdmfText.slice(0, 200));
  await done.screenshot({ path: join(shots, "job-succeeded.png"), fullPage: true });
  const noPicture = await fetch(url + "/jobs/" + failJob.id + "/brush.png");
  check(noPicture.status === 409 && (await noPicture.text()).includes("failed"), "job: a failed job's picture says why (409)");
  const bad = await visit("job-failed", "/jobs/" + failJob.id);
  const reason = await bad.locator(".job-error").innerText();
  check(reason.includes("invalid_input") && reason.includes("dt_s"), "job: the failed job shows its reason", reason);
  check((await bad.locator("main").innerText()).includes("No result: the job failed"), "job: a missing result says why");
  const run1 = await visit("job-running", "/jobs/" + longJob.id);
  const p1 = Number(await run1.locator("#job-state progress").getAttribute("value"));
  await sleep(3000);
  const run2 = await visit("job-running-again", "/jobs/" + longJob.id);
  const p2 = Number(await run2.locator("#job-state progress").getAttribute("value"));
  check(p2 > p1, "job: the running job's progress advances between two loads", `${p1} -> ${p2}`);

  // Unknown ids.
  const none = await visit("sweep-unknown", "/sweeps/999", 404);
  check((await none.locator("main .error").innerText()).includes("no sweep 999"), "unknown sweep: a page that says so");
  const noJob = await visit("job-unknown", "/jobs/%3Cscript%3E", 404);
  check((await noJob.locator("main .error").innerText()).includes('no job "<script>"'), "unknown job id: a page that says so");

  // The study page: while it runs (a note or a partial chart), then finished: the chart (the
  // same SVG as study.svg), a row per run with the failed variant, linked from the home page.
  await visit("study-running", "/studies/" + studyId);
  await api("POST", "/jobs/" + longJob.id + "/cancel", {});
  await until("the study to finish", async () => (await api("GET", "/sweeps/" + studyId)).finished, 600000);
  const st = await visit("study", "/studies/" + studyId);
  const chart = st.locator("#fig-study img");
  await until("the study chart to load", async () => chart.evaluate((i) => i.complete), 60000);
  check((await chart.evaluate((i) => i.naturalWidth)) > 0, "study: the chart is drawn");
  const svgReply = await fetch(url + (await chart.getAttribute("src")));
  const svgText = await svgReply.text();
  check(svgReply.ok && svgText.includes("<svg") && (svgText.match(/rgb\(80%,10%,10%\)/g) || []).length === 1,
    "study: the chart is study.svg with the failed variant on the edge");
  const studyRows = await st.locator("table.study tbody tr").allInnerTexts();
  check(studyRows.length === 1 + 1 + 5, "study: a row for the reference, the convergence check and each variant", studyRows.length + " rows");
  check(studyRows.filter((r) => r.includes("failed:")).length === 1 && studyRows.some((r) => r.includes("dt_s=1e-06")),
    "study: the failed variant is a failed row with its reason");
  const studyCsv = await fetch(url + "/studies/" + studyId + "/study.csv");
  check(studyCsv.ok && (await studyCsv.text()).split("\n").filter(Boolean).length === 1 + 7, "study: the study.csv link (a header and a line per run)");
  const homeAgain = await visit("home-with-study", "/");
  check((await homeAgain.locator(`#sweeps a[href="/studies/${studyId}"]`).count()) === 1, "home: the study is linked");
  const notStudy = await visit("study-not-a-study", "/studies/" + sweep.id, 404);
  check((await notStudy.locator("main .error").innerText()).includes("is not a method study"), "study: a plain sweep has no study page");

  // The probes at the root and the old paths.
  for (const path of ["/healthz", "/api/v1/healthz"]) {
    const r = await fetch(url + path);
    check(r.ok && (await r.json()).status === "ok", path + " answers ok");
  }
  const nSucceeded = (await api("GET", "/jobs?state=succeeded")).jobs.length;  // the sweep's and the study's
  for (const path of ["/metrics", "/api/v1/metrics"]) {
    const r = await fetch(url + path);
    check(r.ok && (await r.text()).includes(`magbrush_jobs{state="succeeded"} ${nSucceeded}`), path + " has the job counts");
  }
  // The small screenshots of docs/dashboard.md: half scale, the top of each page.
  if (docsShots) {
    const docs = await browser.newContext({ viewport: { width: 1200, height: 760 }, deviceScaleFactor: 0.5 });
    for (const [name, path, height] of [["home", "/", 620], ["sweep", "/sweeps/" + sweep.id, 1500],
      ["job", "/jobs/" + succeeded[1], 1900], ["running", "/jobs/" + longJob.id, 520]]) {
      const page = await docs.newPage();
      await page.setViewportSize({ width: 1200, height });
      await page.goto(url + path, { waitUntil: "load" });
      await page.locator("img.picture").evaluateAll((is) => Promise.all(is.map((i) => i.decode().catch(() => 0))));
      await page.screenshot({ path: join(docsShots, name + ".png") });
    }
    await docs.close();
  }
} catch (e) {
  check(false, "browser test ran to the end", e.stack || String(e));
  console.log(serverLog.slice(-2000));
} finally {
  if (browser) await browser.close();
  serve.kill("SIGTERM");
  await new Promise((r) => (serve.exitCode !== null ? r() : serve.on("exit", r)));
}
writeFileSync(join(work, "wall_time_s.txt"), ((Date.now() - started) / 1000).toFixed(1) + "\n");
console.log(`browser test: ${((Date.now() - started) / 1000).toFixed(1)} s, screenshots in ${shots}`);
console.log(`${passed} passed, ${failed} failed`);
process.exit(failed ? 1 : 0);
