#include "core/phase_timer.h"

#include <gtest/gtest.h>

#include <chrono>
#include <thread>

namespace magbrush {
namespace phase_timer_test {

void sleep_ms(int ms) { std::this_thread::sleep_for(std::chrono::milliseconds(ms)); }

TEST(PhaseTimer, DisabledScopesRecordNothing) {
  PhaseTimes::enable(false);
  PhaseTimes::reset();
  {
    PhaseScope s(Phase::kContactPass);
    sleep_ms(2);
  }
  EXPECT_EQ(PhaseTimes::seconds(Phase::kContactPass), 0.0);
}

TEST(PhaseTimer, NestedScopeIsTakenOutOfTheEnclosingOne) {
  PhaseTimes::reset();
  PhaseTimes::enable(true);
  {
    PhaseScope outer(Phase::kContactPass);
    {
      PhaseScope inner(Phase::kContactList);
      sleep_ms(50);
    }
    sleep_ms(2);
  }
  PhaseTimes::enable(false);
  const double inner = PhaseTimes::seconds(Phase::kContactList);
  const double outer = PhaseTimes::seconds(Phase::kContactPass);
  // A sleep lasts at least its time; the outer phase holds only its own 2 ms, not the inner 50
  // (bounds loose for a loaded machine: a sleep may overrun, never underrun).
  EXPECT_GE(inner, 0.050);
  EXPECT_GE(outer, 0.002);
  EXPECT_LT(outer, inner);
  EXPECT_EQ(PhaseTimes::seconds(Phase::kWalls), 0.0);
}

TEST(PhaseTimer, EveryPhaseHasAName) {
  for (int k = 0; k < static_cast<int>(Phase::kCount); ++k) {
    EXPECT_STRNE(phase_name(static_cast<Phase>(k)), "");
  }
  EXPECT_STREQ(phase_name(Phase::kDipoleForces), "dipole_forces");
}

}  // namespace phase_timer_test
}  // namespace magbrush
