// `magbrush field` end to end: the real executable on a real spec, real files.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "io/hdf5_file.h"
#include "jobs/temp_dir.h"

namespace magbrush {
namespace field_command_test {

namespace fs = std::filesystem;

using testing::TempDir;

// Runs `magbrush field ARGS`, returns its exit status; stdout and stderr go to files in `dir`.
int run(const std::string& args, const fs::path& dir, std::string* out, std::string* err) {
  const std::string cmd = std::string(MAGBRUSH_BINARY) + " field " + args + " >" +
                          (dir / "out").string() + " 2>" + (dir / "err").string();
  const int status = std::system(cmd.c_str());
  auto slurp = [](const fs::path& p) {
    std::ifstream in(p);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  };
  if (out) *out = slurp(dir / "out");
  if (err) *err = slurp(dir / "err");
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

void write(const fs::path& p, const nlohmann::json& j) { std::ofstream(p) << j.dump(); }

TEST(FieldCommand, WritesBothConfigurationsCsvAndPictures) {
  ASSERT_TRUE(fs::exists(MAGBRUSH_BINARY)) << "build the magbrush executable first";
  TempDir t;
  // A coarse grid keeps the test quick.
  write(t.path() / "spec.json", {{"magnets", {{"counter_magnet", {{"angle_deg", 5.0}}}}},
                                 {"outputs", {{"field_map", {{"spacing_m", 2e-4}}}}}});
  std::string out, err;
  const std::string base = (t.path() / "f").string();
  ASSERT_EQ(run((t.path() / "spec.json").string() + " -o " + base + ".h5 --csv " + base +
                    ".csv --png " + base + ".png --svg " + base + ".svg",
                t.path(), &out, &err),
            0)
      << err;
  const nlohmann::json summary = nlohmann::json::parse(out);
  // The counter magnet strengthens the field in the gap (FieldAssembly tests give why).
  EXPECT_GT(summary["magnetic"]["mid_gap_B_x_T"].get<double>(),
            summary["magnetic_without_counter"]["mid_gap_B_x_T"].get<double>());
  H5File f = H5File::open_read_only(base + ".h5");
  EXPECT_TRUE(f.contains("fields/magnetic/B_abs_T"));
  EXPECT_TRUE(f.contains("fields/magnetic_without_counter/B_x_T"));
  EXPECT_EQ(f.open_group("fields/magnetic").attribute_int64("counter_magnet_included"), 1);
  // 7.0..13.6 mm by 0.2 mm: 34 columns; -4..4 mm: 41 rows; CSV has a header and a row each.
  EXPECT_EQ(f.open_dataset("fields/magnetic/B_y_T").shape(), (std::vector<hsize_t>{41, 34}));
  std::ifstream csv(base + ".csv");
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line.rfind("x_m,y_m,inside_magnet,B_x_T,B_y_T,B_abs_T,B_x_T_without_counter", 0), 0u);
  std::size_t rows = 0;
  while (std::getline(csv, line)) ++rows;
  EXPECT_EQ(rows, 41u * 34u);
  EXPECT_GT(fs::file_size(base + ".png"), 10000u);
  EXPECT_GT(fs::file_size(base + ".svg"), 10000u);
}

TEST(FieldCommand, NoCounterWritesOneFieldAndBadSpecExitsTwoWithPointer) {
  ASSERT_TRUE(fs::exists(MAGBRUSH_BINARY)) << "build the magbrush executable first";
  TempDir t;
  write(t.path() / "spec.json", {{"outputs", {{"field_map", {{"spacing_m", 4e-4}}}}}});
  const std::string h5 = (t.path() / "g.h5").string();
  std::string err;
  ASSERT_EQ(run((t.path() / "spec.json").string() + " -o " + h5 + " --no-counter", t.path(),
                nullptr, &err),
            0)
      << err;
  H5File f = H5File::open_read_only(h5);
  EXPECT_FALSE(f.contains("fields/magnetic_without_counter"));
  EXPECT_EQ(f.open_group("fields/magnetic").attribute_int64("counter_magnet_included"), 0);

  write(t.path() / "bad.json", {{"magnets", {{"counter_magnet", {{"angle_deg", 95.0}}}}}});
  const std::string bad_out = (t.path() / "bad.h5").string();
  EXPECT_EQ(run((t.path() / "bad.json").string() + " -o " + bad_out, t.path(), nullptr, &err), 2);
  EXPECT_NE(err.find("/magnets/counter_magnet/angle_deg"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(bad_out));
}

}  // namespace field_command_test
}  // namespace magbrush
