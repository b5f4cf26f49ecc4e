// `magbrush study` end to end: the real executable on schemas/examples/study-tiny.json (300
// carriers, a 0.1 ms window), real HDF5 results, the CSV, the chart and the report.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "jobs/temp_dir.h"

namespace magbrush {
namespace study_command_test {

namespace fs = std::filesystem;
using testing::file_text;

// CSV rows as cells (no quoted commas in the columns read here but the message, which is last
// of the failure columns and quoted: split honouring quotes).
std::vector<std::vector<std::string>> read_csv(const fs::path& p) {
  std::vector<std::vector<std::string>> rows;
  std::ifstream in(p);
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> cells(1);
    bool quoted = false;
    for (std::size_t k = 0; k < line.size(); ++k) {
      const char c = line[k];
      if (c == '"') {
        if (quoted && k + 1 < line.size() && line[k + 1] == '"') {
          cells.back() += '"';
          ++k;
        } else {
          quoted = !quoted;
        }
      } else if (c == ',' && !quoted) {
        cells.emplace_back();
      } else {
        cells.back() += c;
      }
    }
    rows.push_back(cells);
  }
  return rows;
}

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) {
    ++n;
  }
  return n;
}

int run_study(const fs::path& out, int threads) {
  const std::string cmd = std::string(MAGBRUSH_BINARY) + " study " + MAGBRUSH_SOURCE_DIR +
                          "/schemas/examples/study-tiny.json -o " + out.string() + " --threads " +
                          std::to_string(threads) + " > " + (out.string() + ".out") + " 2> " +
                          (out.string() + ".err");
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// The CSV without the wall-time columns (which differ between runs).
std::vector<std::vector<std::string>> without_wall_columns(
    std::vector<std::vector<std::string>> rows) {
  const std::vector<std::string> header = rows.at(0);
  for (auto& r : rows) {
    std::vector<std::string> kept;
    for (std::size_t c = 0; c < r.size(); ++c) {
      const std::string& h = header.at(c);
      if (h == "wall_s" || h == "wall_s_per_simulated_ms" || h == "particle_steps_per_s" ||
          h == "on_front" || h == "recommended") {
        continue;  // the front and recommendation order runs by their cost
      }
      kept.push_back(r[c]);
    }
    r = kept;
  }
  return rows;
}

TEST(StudyCommand, TinyStudyWritesCsvChartReportWithOneEntryPerVariant) {
  ASSERT_TRUE(fs::exists(MAGBRUSH_BINARY)) << "build the magbrush executable first";
  testing::TempDir t;
  const fs::path out = t.path() / "study";
  ASSERT_EQ(run_study(out, 1), 0) << file_text(out.string() + ".err");

  // study.csv: the reference, the convergence check and the five variants.
  const auto rows = read_csv(out / "study.csv");
  ASSERT_EQ(rows.size(), 1u + 1u + 1u + 5u) << file_text(out / "study.csv");
  const auto& header = rows[0];
  auto col = [&](const std::string& name) {
    for (std::size_t c = 0; c < header.size(); ++c) {
      if (header[c] == name) return c;
    }
    ADD_FAILURE() << "no column " << name;
    return std::size_t{0};
  };
  for (const auto& r : rows) ASSERT_EQ(r.size(), header.size());
  EXPECT_EQ(rows[1][col("kind")], "reference");
  EXPECT_EQ(rows[1][col("seeds")], "2");
  EXPECT_EQ(rows[2][col("kind")], "convergence");
  int failed = 0, ok = 0;
  for (std::size_t k = 3; k < rows.size(); ++k) {
    const auto& r = rows[k];
    if (r[col("outcome")] == "failed") {
      ++failed;
      // dt 1e-6 s is 5.5 x the critical step: the monitor stops it within a few steps and the
      // row says which check and at which step.
      EXPECT_EQ(r[col("name")], "dt_s=1e-06");
      EXPECT_FALSE(r[col("failed_code")].empty());
      EXPECT_FALSE(r[col("failed_step")].empty());
      EXPECT_FALSE(r[col("failed_message")].empty());
      EXPECT_TRUE(r[col("shear_per_contact_uN_mean")].empty());
      EXPECT_TRUE(fs::exists(out / "runs" / "dt_s_1e-06-seed1.failed.h5"));
    } else {
      ++ok;
      EXPECT_EQ(r[col("outcome")], "ok");
      EXPECT_FALSE(r[col("shear_per_contact_uN_deviation_percent")].empty()) << r[col("name")];
      EXPECT_FALSE(r[col("shear_per_contact_uN_deviation_se")].empty());
      EXPECT_GT(std::stod(r[col("wall_s_per_simulated_ms")]), 0.0);
      EXPECT_GT(std::stod(r[col("particle_steps_per_s")]), 0.0);
    }
  }
  EXPECT_EQ(failed, 1);
  EXPECT_EQ(ok, 4);

  // The chart: one marker per variant, in the variants' colours (cairo writes one path per
  // marker with its colour; failed runs in red on the top edge).
  const std::string svg = file_text(out / "study.svg");
  ASSERT_NE(svg.find("<svg"), std::string::npos);
  EXPECT_EQ(count(svg, "rgb(10%,30%,70%)"), 4u) << "one marker per ok variant";
  EXPECT_EQ(count(svg, "rgb(80%,10%,10%)"), 1u) << "one marker for the failed variant";

  // The report: the noise, the convergence, every variant, the recommendation.
  const std::string report = file_text(out / "report.md");
  for (const char* part :
       {"## Noise", "## The reference's convergence", "## Variants", "## Pareto front",
        "## Recommended settings", "dt_s=1e-06", "failed: "}) {
    EXPECT_NE(report.find(part), std::string::npos) << part;
  }
  // noise.csv: the standard error against block length, a plateau row per metric and seed.
  const auto noise = read_csv(out / "noise.csv");
  ASSERT_GT(noise.size(), 1u);
  std::size_t plateaus = 0;
  for (const auto& r : noise) plateaus += !r.back().empty() && r.back() != "plateau";
  EXPECT_EQ(plateaus, 7u * 2u);  // seven series metrics (all but the field fluctuation), 2 seeds

  // Deterministic: the same study again gives the same CSV but for the wall-time columns.
  const fs::path again = t.path() / "again";
  ASSERT_EQ(run_study(again, 1), 0) << file_text(again.string() + ".err");
  EXPECT_EQ(without_wall_columns(read_csv(again / "study.csv")), without_wall_columns(rows));
}

}  // namespace study_command_test
}  // namespace magbrush
