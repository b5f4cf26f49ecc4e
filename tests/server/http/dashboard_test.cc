// The dashboard's pages in process: a real server on a free loopback port, a real SQLite file,
// workers played by HTTP clients through the worker protocol (the results are placeholders;
// tests/browser/dashboard_test.mjs runs real workers and a real browser). Checks what a page
// must never do: show spec text unescaped, answer an unknown id or name with a broken or blank
// page, or fetch anything from elsewhere; and the numbers the charts draw.
#include <gtest/gtest.h>

#include <fstream>
#include <regex>

#include "jobs/canonical_spec.h"
#include "jobs/example_specs.h"
#include "jobs/temp_dir.h"
#include "server/http/dashboard_chart.h"
#include "server/http/html.h"
#include "server/http/http_server.h"
#include "tests/server/http/test_api_options.h"

namespace magbrush {
namespace dashboard_test {

using nlohmann::json;
using testing::load_example;
using testing::TempDir;

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

class DashboardTest : public ::testing::Test {
 protected:
  void SetUp() override {
    queue_ = std::make_unique<Queue>(dir_.file("magbrush.db"));
    ApiOptions o = testing::test_api_options(dir_);
    ListenOptions l;
    l.port = 0;
    server_ = std::make_unique<ApiServer>(*queue_, o, l);
    server_->start();
  }
  void TearDown() override { server_->stop(); }
  httplib::Result get(const std::string& path) {
    httplib::Client c("127.0.0.1", server_->port());
    return c.Get(path.c_str());
  }
  json post(const std::string& path, const json& body) {
    httplib::Client c("127.0.0.1", server_->port());
    auto r = c.Post(("/api/v1" + path).c_str(), body.dump(), "application/json");
    EXPECT_TRUE(r && r->status < 300) << (r ? r->body : "no reply");
    return json::parse(r->body);
  }
  // Plays a worker: claims the next job and completes it with `summary` (placeholder bytes
  // after the HDF5 signature as the result file).
  std::int64_t complete_next(const json& summary) {
    const json lease = post("/leases", {{"worker", "test-worker"}});
    const std::string base = "/api/v1/leases/" + lease["lease"].get<std::string>();
    httplib::Client c("127.0.0.1", server_->port());
    EXPECT_EQ(c.Put((base + "/result").c_str(),
                    std::string("\x89HDF\r\n\x1a\n\0not an HDF5 file", 25), "application/x-hdf5")
                  ->status,
              200);
    EXPECT_EQ(
        c.Post((base + "/complete").c_str(), json{{"summary", summary}}.dump(), "application/json")
            ->status,
        200);
    return lease["job_id"].get<std::int64_t>();
  }
  // A coercivity sweep whose jobs report shear = 2 ratio + 1 uN: the fit is exact.
  std::int64_t finished_coercivity_sweep(const std::string& name) {
    json sweep = load_example("coercivity-sweep.json");
    sweep["name"] = name;
    const json reply = post("/sweeps", sweep);
    for (std::size_t k = 0; k < reply["jobs"].size(); ++k) {
      const std::int64_t id = reply["jobs"][k]["id"].get<std::int64_t>();
      const double r =
          queue_->job(id)->params["/magnets/counter_magnet/coercivity_ratio"].get<double>();
      EXPECT_EQ(complete_next({{"shear_per_contact_uN_mean", 2.0 * r + 1.0},
                               {"shear_per_contact_uN_stderr", 0.05},
                               {"carriers_in_nip_mean", 100.0 + 10.0 * r},
                               {"carriers_in_nip_stderr", 1.0}}),
                id);
    }
    return reply["id"].get<std::int64_t>();
  }

  TempDir dir_;
  std::unique_ptr<Queue> queue_;
  std::unique_ptr<ApiServer> server_;
};

TEST(Html, EscapesMarkupAndKeepsLineBreaks) {
  EXPECT_EQ(html::escape("<script>alert('x') & \"y\"</script>"),
            "&lt;script&gt;alert(&#39;x&#39;) &amp; &quot;y&quot;&lt;/script&gt;");
  EXPECT_EQ(html::escape("a\nb\x01"), "a\nb\\x01");
  EXPECT_EQ(html::escape("\xff<"), "\\xFF&lt;");  // invalid UTF-8 shown, never passed on
  EXPECT_EQ(html::url_encode("/a b&c"), "%2Fa%20b%26c");
}

TEST(Chart, FitLineMatchesTheClosedForm) {
  // y = 3 x - 1 exactly, then one point off the line: slope, intercept and R^2 by hand.
  std::vector<http::ChartPoint> p = {{0, -1}, {1, 2}, {2, 5}};
  auto f = http::fit_line(p);
  ASSERT_TRUE(f);
  EXPECT_NEAR(f->slope, 3.0, 1e-12);
  EXPECT_NEAR(f->intercept, -1.0, 1e-12);
  EXPECT_NEAR(f->r2, 1.0, 1e-12);
  // (0,0), (1,1), (2,1): mx = 1, my = 2/3, Sxx = 2, Sxy = 1, Syy = 2/3 -> slope 1/2,
  // intercept 1/6, R^2 = Sxy^2 / (Sxx Syy) = 3/4.
  p = {{0, 0}, {1, 1}, {2, 1}};
  f = http::fit_line(p);
  EXPECT_NEAR(f->slope, 0.5, 1e-12);
  EXPECT_NEAR(f->intercept, 1.0 / 6.0, 1e-12);
  EXPECT_NEAR(f->r2, 0.75, 1e-12);
  EXPECT_FALSE(http::fit_line({{1, 1}, {1, 2}}));  // all x equal
  EXPECT_FALSE(http::fit_line({{1, 1}}));
}

TEST(Chart, OnePointPerJobAndAFrameWithoutData) {
  http::Chart c;
  c.title = "t <b>";
  c.series = {{"a", {{0, 1, 0.1, 7}, {1, 2, 0.1, 8}}}, {"b", {{0.5, 3, 0, 9}}}};
  const std::string svg = http::chart_svg(c);
  EXPECT_EQ(count(svg, "class=\"pt\""), 3u);
  EXPECT_EQ(count(svg, "class=\"err\""), 2u);  // no bar for a zero error
  EXPECT_NE(svg.find("data-job=\"9\""), std::string::npos);
  EXPECT_NE(svg.find("t &lt;b&gt;"), std::string::npos);
  EXPECT_EQ(svg.find("<b>"), std::string::npos);
  http::Chart empty;
  EXPECT_NE(http::chart_svg(empty).find("no data"), std::string::npos);
}

TEST_F(DashboardTest, HealthAndMetricsAnswerAtTheRootAndUnderTheApi) {
  for (const char* path : {"/healthz", "/api/v1/healthz"}) {
    auto r = get(path);
    ASSERT_EQ(r->status, 200) << path;
    EXPECT_EQ(json::parse(r->body)["status"], "ok");
  }
  auto root = get("/metrics"), api = get("/api/v1/metrics");
  ASSERT_EQ(root->status, 200);
  EXPECT_EQ(root->body, api->body);
  EXPECT_EQ(root->get_header_value("Content-Type"), "text/plain; version=0.0.4");
}

TEST_F(DashboardTest, EmptyQueueIsAPageThatSaysSo) {
  auto r = get("/");
  ASSERT_EQ(r->status, 200);
  EXPECT_EQ(r->get_header_value("Content-Type"), "text/html; charset=utf-8");
  EXPECT_NE(r->body.find("No sweep yet"), std::string::npos);
  EXPECT_NE(r->body.find("No job is running"), std::string::npos);
}

TEST_F(DashboardTest, SweepNamedScriptShowsAsTextOnEveryPage) {
  const std::int64_t id = finished_coercivity_sweep("<script>alert(1)</script>");
  for (const std::string& path :
       std::vector<std::string>{"/", "/sweeps/" + std::to_string(id), "/jobs/1"}) {
    auto r = get(path);
    ASSERT_EQ(r->status, 200) << path;
    EXPECT_EQ(r->body.find("<script>alert"), std::string::npos) << path;
    EXPECT_EQ(count(r->body, "<script"), 1u) << path;  // only the dashboard's own script
  }
  EXPECT_NE(get("/sweeps/" + std::to_string(id))->body.find("&lt;script&gt;alert(1)"),
            std::string::npos);
}

TEST_F(DashboardTest, CoercivityChartHasAPointPerJobAndTheExactFit) {
  const std::int64_t id = finished_coercivity_sweep("coercivity");
  const std::string page = get("/sweeps/" + std::to_string(id))->body;
  const std::size_t jobs = load_example("coercivity-sweep.json")["axes"][0]["values"].size();
  const auto at = page.find("id=\"fig-shear-coercivity\"");
  ASSERT_NE(at, std::string::npos);
  const std::string figure = page.substr(at, page.find("</figure>", at) - at);
  EXPECT_EQ(count(figure, "class=\"pt\""), jobs);
  EXPECT_NE(figure.find("class=\"fit\""), std::string::npos);
  // shear = 2 ratio + 1 exactly: slope 2, intercept 1, R^2 = 1.
  EXPECT_NE(figure.find("slope 2 uN per unit ratio, intercept 1 uN, R<sup>2</sup> = 1.000"),
            std::string::npos)
      << figure.substr(figure.find("<figcaption>"));
  // The summary table has a row per job, and links to CSV and JSON.
  EXPECT_EQ(count(page, "<tr><td class=\"num\"><a href=\"/jobs/"), jobs);
  EXPECT_NE(page.find("/api/v1/summary?sweep=" + std::to_string(id) + "&amp;format=csv"),
            std::string::npos);
}

TEST_F(DashboardTest, UnknownIdsArePagesThatSaySoWith404) {
  for (const auto& [path, text] : std::vector<std::pair<std::string, std::string>>{
           {"/sweeps/999", "no sweep 999"},
           {"/jobs/12345", "no job 12345"},
           {"/sweeps/abc", "no sweep &quot;abc&quot;"},
           {"/jobs/%3Cb%3E", "no job &quot;&lt;b&gt;&quot;"},
           {"/static/nothing.js", "no static file"}}) {
    auto r = get(path);
    ASSERT_TRUE(r) << path;
    EXPECT_EQ(r->status, 404) << path;
    EXPECT_EQ(r->get_header_value("Content-Type"), "text/html; charset=utf-8") << path;
    EXPECT_NE(r->body.find(text), std::string::npos) << path << "\n" << r->body;
  }
}

TEST_F(DashboardTest, UnknownMetricAxisOrSortIsAMessageNotABrokenChart) {
  const std::int64_t id = finished_coercivity_sweep("names");
  const std::string base = "/sweeps/" + std::to_string(id);
  for (const auto& [query, text] : std::vector<std::pair<std::string, std::string>>{
           {"?y=no_such_metric", "no summary metric &quot;no_such_metric&quot;"},
           {"?x=%2Fno%2Fsuch", "no swept parameter &quot;/no/such&quot;"},
           {"?x=%3Cimg%20src%3Dx%3E", "&quot;&lt;img src=x&gt;&quot;"},
           {"?sort=nope", "cannot sort by &quot;nope&quot;"},
           {"?sort=job_id&order=sideways", "order must be asc or desc"}}) {
    auto r = get(base + query);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 400) << query;
    EXPECT_NE(r->body.find(text), std::string::npos) << query;
    EXPECT_EQ(r->body.find("<img"), std::string::npos) << query;
    EXPECT_NE(r->body.find("class=\"summary\""), std::string::npos) << query;  // rest is there
  }
  auto ok = get(base + "?x=%2Fmagnets%2Fcounter_magnet%2Fcoercivity_ratio&y=carriers_in_nip_mean");
  EXPECT_EQ(ok->status, 200);
  EXPECT_NE(ok->body.find("id=\"fig-picked\""), std::string::npos);
}

TEST_F(DashboardTest, SweepWithoutResultsSaysSoAndStillChecksNames) {
  post("/sweeps", load_example("small-sweep.json"));
  auto r = get("/sweeps/1");
  ASSERT_EQ(r->status, 200);
  EXPECT_NE(r->body.find("No results yet: a row appears here for every job that succeeds (3 "
                         "queued"),
            std::string::npos);
  EXPECT_NE(r->body.find("The charts need at least one succeeded job"), std::string::npos);
  for (const char* query : {"?sort=zz", "?y=zz"}) {
    r = get(std::string("/sweeps/1") + query);
    EXPECT_EQ(r->status, 400) << query;
    EXPECT_NE(r->body.find("&quot;zz&quot;"), std::string::npos) << query;
  }
}

TEST_F(DashboardTest, JobStatesAndMissingResultsSayWhy) {
  post("/jobs", load_example("small.json"));
  std::string page = get("/jobs/1")->body;
  EXPECT_NE(page.find("No result yet: the job is queued"), std::string::npos);
  EXPECT_EQ(get("/jobs/1/brush.png")->status, 409);
  const json lease = post("/leases", {{"worker", "w-1"}});
  const std::string base = "/leases/" + lease["lease"].get<std::string>();
  post(base + "/heartbeat", {{"fraction", 0.25}, {"simulated_time_s", 0.001}, {"phase", "warmup"}});
  page = get("/jobs/1")->body;
  EXPECT_NE(page.find("<progress max=\"1\" value=\"0.2500\">"), std::string::npos);
  EXPECT_NE(get("/")->body.find("<td>w-1</td><td><a href=\"/jobs/1\">"), std::string::npos);
  post(base + "/fail", {{"code", "diverged"}, {"message", "energy <grew> at step 7"}});
  page = get("/jobs/1")->body;
  EXPECT_NE(page.find("<strong>diverged</strong>: energy &lt;grew&gt; at step 7"),
            std::string::npos);
  EXPECT_NE(page.find("No result: the job failed (diverged)."), std::string::npos);
  // A succeeded job whose result file is unreadable says so instead of drawing nothing.
  post("/jobs?rerun=true", load_example("small.json"));
  complete_next({{"carriers_in_nip_mean", 1.0}});
  page = get("/jobs/2")->body;
  EXPECT_NE(page.find("The result file of this job cannot be read"), std::string::npos);
  EXPECT_EQ(get("/jobs/2/brush.png")->status, 500);
}

TEST_F(DashboardTest, PagesFetchNothingFromElsewhereAndTheAssetsAreEmbedded) {
  finished_coercivity_sweep("local");
  for (const char* path : {"/", "/sweeps/1", "/jobs/1"}) {
    const std::string page = get(path)->body;
    EXPECT_FALSE(std::regex_search(page, std::regex("(src|href)=\"(https?:)?//"))) << path;
  }
  auto css = get("/static/dashboard.css"), js = get("/static/dashboard.js");
  ASSERT_EQ(css->status, 200);
  ASSERT_EQ(js->status, 200);
  EXPECT_EQ(css->get_header_value("Content-Type"), "text/css; charset=utf-8");
  std::ifstream in(std::string(MAGBRUSH_SOURCE_DIR) + "/server/web/dashboard.js");
  const std::string on_disk((std::istreambuf_iterator<char>(in)), {});
  EXPECT_EQ(js->body, on_disk);
}

}  // namespace dashboard_test
}  // namespace magbrush
