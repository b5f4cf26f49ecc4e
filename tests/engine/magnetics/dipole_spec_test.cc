#include "magnetics/dipole_spec.h"

#include <string>

#include <gtest/gtest.h>

#include "core/error.h"

namespace magbrush {
namespace {

using nlohmann::json;

std::string error_of(const json& section) {
  try {
    parse_dipoles(section, "/dipoles");
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), Code::kInvalidInput);
    return e.what();
  }
  ADD_FAILURE() << "accepted " << section.dump();
  return "";
}

TEST(DipoleSpec, EmptySectionGivesPaperDefaults) {
  const InducedDipoleOptions o = parse_dipoles(json::object(), "/dipoles");
  EXPECT_EQ(o, InducedDipoleOptions{});
  EXPECT_EQ(o.relative_permeability, 1e4);  // Mio et al. 2008, after eq. (12)
  EXPECT_EQ(o.method, DipoleMethod::kMutual);
}

TEST(DipoleSpec, RoundTripsEveryKey) {
  const json j = {{"method", "mutual"},       {"relative_permeability", 500.0},
                  {"cutoff_diameters", 4.5},  {"skin_diameters", 0.35},
                  {"solver", "fixed_point"},  {"tolerance", 1e-8},
                  {"max_iterations", 77},     {"damping", 0.7},
                  {"on_divergence", "error"}, {"update_interval_steps", 10},
                  {"predictor", "linear"},    {"inner_tolerance_ratio", 0.5}};
  const InducedDipoleOptions o = parse_dipoles(j, "/dipoles");
  EXPECT_EQ(o.solver, DipoleSolver::kFixedPoint);
  EXPECT_EQ(o.on_divergence, DivergencePolicy::kError);
  EXPECT_EQ(o.update_interval_steps, 10);
  EXPECT_EQ(to_json(o), j);
  EXPECT_EQ(parse_dipoles(to_json(o), "/dipoles"), o);
}

TEST(DipoleSpec, RejectsBadValuesNamingPointerAndRange) {
  std::string e = error_of({{"relative_permeability", 0.9}});
  EXPECT_NE(e.find("/dipoles/relative_permeability"), std::string::npos) << e;
  EXPECT_NE(e.find("[1,"), std::string::npos) << e;
  e = error_of({{"cutoff_diameters", 0.5}});
  EXPECT_NE(e.find("/dipoles/cutoff_diameters"), std::string::npos) << e;
  e = error_of({{"tolerance", 0.0}});
  EXPECT_NE(e.find("/dipoles/tolerance"), std::string::npos) << e;
  EXPECT_NE(e.find("(0, 0.5]"), std::string::npos) << e;
  e = error_of({{"tolerance", -1.0}});
  EXPECT_NE(e.find("/dipoles/tolerance"), std::string::npos) << e;
  EXPECT_NE(e.find("(0, 0.5]"), std::string::npos) << e;
  e = error_of({{"update_interval_steps", 0}});
  EXPECT_NE(e.find("/dipoles/update_interval_steps"), std::string::npos) << e;
  e = error_of({{"max_iterations", 2.5}});
  EXPECT_NE(e.find("must be an integer"), std::string::npos) << e;
  e = error_of({{"solver", "gauss"}});
  EXPECT_NE(e.find("\"krylov\", \"fixed_point\""), std::string::npos) << e;
  e = error_of({{"cutoff", 3}});
  EXPECT_NE(e.find("unknown key 'cutoff'"), std::string::npos) << e;
  e = error_of({{"damping", "1"}});
  EXPECT_NE(e.find("must be a number"), std::string::npos) << e;
  e = error_of(json::array());
  EXPECT_NE(e.find("must be a JSON object"), std::string::npos) << e;
}

}  // namespace
}  // namespace magbrush
