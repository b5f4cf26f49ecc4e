// The paper's Table I (Mio et al. 2008): installing the counter magnet (coercivity ratio 0.45,
// angle 0 deg) raises the number of carriers in the nip (3446.7 -> 4741.9) and the shearing
// force per brush contact on the development roll (1.50 -> 3.18 uN).
//
// The two Table I specs of schemas/examples, shortened to the small scene of small.json
// (1,200 carriers, +-12 deg, 3 ms with 1 ms of warm-up, dt 5e-8 s), run through run_job (what
// `magbrush run` calls), both at once on their own threads. The electric solve is switched off:
// it does not act on the carriers. The test asks for the direction the paper found, each
// difference larger than 3 combined standard errors of the block averages.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <future>
#include <nlohmann/json.hpp>

#include "jobs/temp_dir.h"
#include "scene/job_runner.h"

namespace magbrush {
namespace table1_test {

nlohmann::json read_example(const std::string& name) {
  std::ifstream in(std::string(MAGBRUSH_SOURCE_DIR) + "/schemas/examples/" + name);
  return nlohmann::json::parse(in);
}

nlohmann::json shortened_table1(const std::string& name) {
  nlohmann::json spec = read_example(name);
  nlohmann::json small = read_example("small.json");
  small.erase("magnets");  // the magnets are Table I's
  spec.merge_patch(small);
  spec["electric"] = {{"enabled", false}};
  spec["outputs"]["snapshot_interval_s"] = 1e-3;
  return canonical_job_spec(spec);
}

// (a - b) / sqrt(se_a^2 + se_b^2) for the summary metric `name`.
double separation(const nlohmann::json& a, const nlohmann::json& b, const std::string& name) {
  const double se =
      std::hypot(a[name + "_stderr"].get<double>(), b[name + "_stderr"].get<double>());
  return (a[name + "_mean"].get<double>() - b[name + "_mean"].get<double>()) / se;
}

TEST(Table1Slow, CounterMagnetRaisesCarriersInTheNipAndShearPerContact) {
  testing::TempDir dir;
  const nlohmann::json with_spec = shortened_table1("table1-with.json");
  const nlohmann::json without_spec = shortened_table1("table1-without.json");
  ASSERT_TRUE(with_spec["magnets"]["counter_magnet"]["installed"].get<bool>());
  ASSERT_FALSE(without_spec["magnets"]["counter_magnet"]["installed"].get<bool>());
  auto with = std::async(std::launch::async,
                         [&] { return run_job(with_spec, dir.file("with.h5"), nullptr); });
  const nlohmann::json without = run_job(without_spec, dir.file("without.h5"), nullptr);
  const nlohmann::json installed = with.get();
  std::printf("carriers in nip: without %.1f +- %.1f, with %.1f +- %.1f\n",
              without["carriers_in_nip_mean"].get<double>(),
              without["carriers_in_nip_stderr"].get<double>(),
              installed["carriers_in_nip_mean"].get<double>(),
              installed["carriers_in_nip_stderr"].get<double>());
  std::printf("shear per contact (uN): without %.3f +- %.3f, with %.3f +- %.3f\n",
              without["shear_per_contact_uN_mean"].get<double>(),
              without["shear_per_contact_uN_stderr"].get<double>(),
              installed["shear_per_contact_uN_mean"].get<double>(),
              installed["shear_per_contact_uN_stderr"].get<double>());
  EXPECT_GT(separation(installed, without, "carriers_in_nip"), 3.0);
  EXPECT_GT(separation(installed, without, "shear_per_contact_uN"), 3.0);
}

}  // namespace table1_test
}  // namespace magbrush
