#include "core/error.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace magbrush {
namespace error_test {

TEST(Error, RangeMessageNamesParameterValueAndRange) {
  try {
    require_range("friction coefficient mu_f", -0.1, 0.0, 10.0, "/carriers/friction");
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), Code::kInvalidInput);
    EXPECT_EQ(e.where().pointer, "/carriers/friction");
    const std::string what = e.what();
    EXPECT_NE(what.find("mu_f"), std::string::npos) << what;
    EXPECT_NE(what.find("-0.1"), std::string::npos) << what;
    EXPECT_NE(what.find("[0, 10]"), std::string::npos) << what;
  }
}

TEST(Error, PositiveRejectsZeroNegativeNanAndInf) {
  EXPECT_THROW(require_positive("r", 0.0), Error);
  EXPECT_THROW(require_positive("r", -1.0), Error);
  EXPECT_THROW(require_positive("r", std::nan("")), Error);
  EXPECT_THROW(require_positive("r", std::numeric_limits<double>::infinity()), Error);
  EXPECT_NO_THROW(require_positive("r", 1e-9));
}

}  // namespace error_test
}  // namespace magbrush
