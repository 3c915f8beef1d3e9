// Debouncer: a change is reported once the level has held for the debounce time, stamped with
// the burst's first edge; glitches shorter than that are dropped.
#include <gtest/gtest.h>

#include "soi/cart/gpio/debouncer.hpp"

namespace soi::cart::gpio {
namespace {

constexpr std::int64_t kMs = 1'000'000;

TEST(Debouncer, CleanPressIsReportedAfterTheHoldWithTheEdgeStamp) {
  Debouncer d(10 * kMs, false);
  d.OnEdge(true, 5 * kMs);
  EXPECT_EQ(d.deadline_ns(), 15 * kMs);
  EXPECT_FALSE(d.Poll(15 * kMs - 1));
  EXPECT_FALSE(d.stable_level());
  auto c = d.Poll(15 * kMs);
  ASSERT_TRUE(c);
  EXPECT_TRUE(c->level);
  EXPECT_EQ(c->stamp_ns, 5 * kMs);
  EXPECT_TRUE(d.stable_level());
  EXPECT_FALSE(d.deadline_ns());
  EXPECT_FALSE(d.Poll(100 * kMs));  // reported once
}

TEST(Debouncer, ContactBounceGivesOneChangeStampedAtTheFirstEdge) {
  Debouncer d(10 * kMs, false);
  d.OnEdge(true, 0);
  d.OnEdge(false, 1 * kMs);
  d.OnEdge(true, 2 * kMs);
  d.OnEdge(false, 2 * kMs + 500'000);
  d.OnEdge(true, 3 * kMs);
  // The hold counts from the last edge.
  EXPECT_FALSE(d.Poll(12 * kMs));
  EXPECT_EQ(d.deadline_ns(), 13 * kMs);
  auto c = d.Poll(13 * kMs);
  ASSERT_TRUE(c);
  EXPECT_TRUE(c->level);
  EXPECT_EQ(c->stamp_ns, 0);
}

TEST(Debouncer, GlitchShorterThanTheDebounceIsIgnored) {
  Debouncer d(10 * kMs, false);
  d.OnEdge(true, 0);
  d.OnEdge(false, 3 * kMs);
  EXPECT_FALSE(d.Poll(50 * kMs));
  EXPECT_FALSE(d.stable_level());
  EXPECT_EQ(d.glitches(), 1u);
  // The next real press is still seen, with its own stamp.
  d.OnEdge(true, 60 * kMs);
  auto c = d.Poll(70 * kMs);
  ASSERT_TRUE(c);
  EXPECT_EQ(c->stamp_ns, 60 * kMs);
}

TEST(Debouncer, PulseExactlyAsLongAsTheDebounceStillNeedsTheHold) {
  // High for 10 ms, then back low: polled only after the release edge, the line has not held
  // high for 10 ms since its last edge, so nothing changed.
  Debouncer d(10 * kMs, false);
  d.OnEdge(true, 0);
  d.OnEdge(false, 10 * kMs);
  EXPECT_FALSE(d.Poll(30 * kMs));
  // Polled in between, the press is reported and then the release.
  Debouncer e(10 * kMs, false);
  e.OnEdge(true, 0);
  ASSERT_TRUE(e.Poll(10 * kMs));
  e.OnEdge(false, 12 * kMs);
  auto r = e.Poll(22 * kMs);
  ASSERT_TRUE(r);
  EXPECT_FALSE(r->level);
  EXPECT_EQ(r->stamp_ns, 12 * kMs);
}

TEST(Debouncer, ActiveAtStartReportsTheRelease) {
  Debouncer d(5 * kMs, true);
  EXPECT_TRUE(d.stable_level());
  d.OnEdge(false, 100 * kMs);
  auto c = d.Poll(105 * kMs);
  ASSERT_TRUE(c);
  EXPECT_FALSE(c->level);
}

TEST(Debouncer, RepeatedLevelStillExtendsTheHold) {
  // Two rising events in a row (a falling one lost in between) still mean the contact moved.
  Debouncer d(10 * kMs, false);
  d.OnEdge(true, 0);
  d.OnEdge(true, 8 * kMs);
  EXPECT_FALSE(d.Poll(10 * kMs));
  auto c = d.Poll(18 * kMs);
  ASSERT_TRUE(c);
  EXPECT_EQ(c->stamp_ns, 0);
}

TEST(Debouncer, ZeroDebounceReportsAtTheEdge) {
  Debouncer d(0, false);
  d.OnEdge(true, 7);
  auto c = d.Poll(7);
  ASSERT_TRUE(c);
  EXPECT_EQ(c->stamp_ns, 7);
  // Negative debounce is taken as zero.
  EXPECT_EQ(Debouncer(-5).debounce_ns(), 0);
}

TEST(Debouncer, OutOfOrderStampDoesNotShortenTheHold) {
  Debouncer d(10 * kMs, false);
  d.OnEdge(true, 20 * kMs);
  d.OnEdge(true, 15 * kMs);
  EXPECT_FALSE(d.Poll(29 * kMs));
  EXPECT_TRUE(d.Poll(30 * kMs));
}

TEST(Debouncer, ResetDropsTheBurst) {
  Debouncer d(10 * kMs, false);
  d.OnEdge(true, 0);
  d.Reset(true);
  EXPECT_TRUE(d.stable_level());
  EXPECT_FALSE(d.deadline_ns());
  EXPECT_FALSE(d.Poll(100 * kMs));
}

}  // namespace
}  // namespace soi::cart::gpio
