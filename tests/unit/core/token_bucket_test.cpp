// Token buckets on a fake clock, and text made safe to show.
#include <gtest/gtest.h>
#include <splatcast/core/text.h>
#include <splatcast/core/token_bucket.h>

namespace splatcast::core {
namespace {

constexpr int64_t kSecond = 1'000'000;

TEST(TokenBucket, SpendsTheBurstThenRefillsAtTheRate) {
  TokenBucket b(10, 5, 0);
  int taken = 0;
  for (int i = 0; i < 100; ++i) taken += b.Take(0);
  EXPECT_EQ(taken, 5);
  EXPECT_FALSE(b.Take(50'000));  // 0.5 tokens
  EXPECT_TRUE(b.Take(100'000));  // 1 token after 100 ms at 10/s
  EXPECT_FALSE(b.Take(100'000));
  for (int i = 0; i < 10; ++i) b.Take(100 * kSecond);  // never more than the burst
  EXPECT_TRUE(b.Empty(100 * kSecond));
}

TEST(TokenBucket, WaitUsSaysWhenTheNextTokenComes) {
  TokenBucket b(10, 1, 0);
  EXPECT_EQ(b.WaitUs(0), 0);
  ASSERT_TRUE(b.Take(0));
  EXPECT_EQ(b.WaitUs(0), 100'001);  // 100 ms at 10/s, rounded up
  EXPECT_EQ(b.WaitUs(100'000), 0);
}

TEST(SafeText, ReplacesInvalidBytesAndNeverSplitsACharacter) {
  EXPECT_TRUE(IsValidUtf8("h\xC3\xA9llo \xF0\x9F\x98\x80"));
  EXPECT_FALSE(IsValidUtf8("\xC3"));
  EXPECT_FALSE(IsValidUtf8("\xED\xA0\x80"));  // a surrogate
  EXPECT_FALSE(IsValidUtf8("\xC0\xAF"));      // overlong '/'
  EXPECT_EQ(SafeText("ab\xE2\x82\xAC", 4), "ab");
  EXPECT_EQ(SafeText("ab\xE2\x82\xAC", 5), "ab\xE2\x82\xAC");
  EXPECT_EQ(SafeText("a\xFF"
                     "b",
                     10),
            "a\xEF\xBF\xBD"
            "b");
  for (size_t n = 0; n < 12; ++n)
    EXPECT_TRUE(IsValidUtf8(SafeText("\xF0\x9F\x98\x80\xE2\x82\xAC\xC3\xA9", n)));
}

}  // namespace
}  // namespace splatcast::core
