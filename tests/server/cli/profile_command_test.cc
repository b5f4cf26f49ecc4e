// `magbrush profile` end to end: a real run of the small scene, then the real executable draws
// its brush-speed profile; the printed profile must be the result's own statistics (per bin
// speed_ratio_sum / speed_ratio_count over the statistics window), and bad input exit 2.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "io/hdf5_file.h"
#include "jobs/example_specs.h"
#include "jobs/temp_dir.h"
#include "server/process.h"

namespace magbrush {
namespace profile_command_test {

using nlohmann::json;
using testing::file_text;
using testing::TempDir;

// Runs the executable with `args`; returns the exit status (128 + signal when killed) and
// stdout; stderr goes to `err_file`.
std::pair<int, std::string> run(std::vector<std::string> args, const std::string& err_file) {
  args.insert(args.begin(), MAGBRUSH_BINARY);
  return testing::run_to_end(args, {}, err_file, 300.0);
}

std::vector<std::string> split(const std::string& text, char separator) {
  std::vector<std::string> parts;
  std::stringstream s(text);
  for (std::string part; std::getline(s, part, separator);) parts.push_back(part);
  return parts;
}

TEST(ProfileCommand, PrintsAndDrawsTheResultsOwnSpeedProfile) {
  TempDir dir;
  json spec = testing::load_example("small.json");
  spec["run"]["warmup_s"] = 1e-4;
  spec["run"]["duration_s"] = 4e-4;
  spec["outputs"]["observables_interval_s"] = 2e-5;
  const std::string spec_path = dir.file("tiny.json");
  std::ofstream(spec_path) << spec.dump();
  const std::string result = dir.file("r.h5");
  const std::string err = dir.file("stderr.txt");
  ASSERT_EQ(run({"run", spec_path, "-o", result, "--threads", "1"}, err).first, 0)
      << file_text(err);

  const std::string svg = dir.file("charts/profile.svg");
  const auto [status, out] =
      run({"profile", result, result, "--label", "first", "--label", "second", "-o", svg, "--csv"},
          err);
  ASSERT_EQ(status, 0) << file_text(err);

  const H5File f = H5File::open_read_only(result);
  const std::vector<double> sum = f.read_doubles("/statistics/speed_ratio_sum");
  const std::vector<double> count = f.read_doubles("/statistics/speed_ratio_count");
  const std::vector<std::string> lines = split(out, '\n');
  ASSERT_EQ(lines.size(), sum.size() + 1) << out;
  EXPECT_EQ(lines[0], "angle_deg,first,second");
  // The bins' centres, evenly over the sector of the run's canonical spec.
  const json canonical = json::parse(f.read_string("/parameters/job_spec"));
  const double start = canonical["geometry"]["sector_start_deg"].get<double>();
  const double end = canonical["geometry"]["sector_end_deg"].get<double>();
  const double width = (end - start) / double(sum.size());
  int filled = 0;
  for (std::size_t b = 0; b < sum.size(); ++b) {
    const std::vector<std::string> cells = split(lines[b + 1], ',');
    ASSERT_GE(cells.size(), 2u) << lines[b + 1];
    EXPECT_NEAR(std::stod(cells[0]), start + (b + 0.5) * width, 1e-5 * std::abs(width));
    if (count[b] == 0) {
      EXPECT_EQ(cells[1], "") << "an empty bin prints no value";
      continue;
    }
    ++filled;
    ASSERT_EQ(cells.size(), 3u) << lines[b + 1];
    // Printed with 6 significant digits.
    EXPECT_NEAR(std::stod(cells[1]), sum[b] / count[b], 1e-5 * sum[b] / count[b]);
    EXPECT_EQ(cells[1], cells[2]);
  }
  EXPECT_GT(filled, 10) << "the small scene's carriers fill most bins";

  // One line per result, the nip window shaded.
  const std::string drawn = file_text(svg);
  std::size_t lines_drawn = 0;
  for (std::size_t at = drawn.find("class=\"series\""); at != std::string::npos;
       at = drawn.find("class=\"series\"", at + 1)) {
    ++lines_drawn;
  }
  EXPECT_EQ(lines_drawn, 2u);
  EXPECT_NE(drawn.find("first"), std::string::npos);
  EXPECT_NE(drawn.find("second"), std::string::npos);
}

TEST(ProfileCommand, RefusesMismatchedLabelsAndUnreadableFiles) {
  TempDir dir;
  const std::string err = dir.file("stderr.txt");
  const std::string missing = dir.file("missing.h5");
  EXPECT_EQ(run({"profile", missing, "--csv"}, err).first, 3);
  EXPECT_NE(file_text(err).find("missing.h5"), std::string::npos) << file_text(err);
  EXPECT_EQ(run({"profile", missing, "--label", "a", "--label", "b", "--csv"}, err).first, 2);
  EXPECT_NE(file_text(err).find("--label given 2 times for 1 results"), std::string::npos)
      << file_text(err);
  EXPECT_EQ(run({"profile", missing}, err).first, 2);
  EXPECT_NE(file_text(err).find("give -o FILE.svg or --csv"), std::string::npos) << file_text(err);
}

}  // namespace profile_command_test
}  // namespace magbrush
