// The foundation every module shares: digests, UTC timestamps and axis file keys.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "ypsrig/foundation/axis.hpp"
#include "ypsrig/foundation/digest.hpp"
#include "ypsrig/foundation/utc.hpp"

namespace ypsrig {
namespace {

// FIPS 180-2 test vector for "abc".
constexpr const char* kAbcSha256 =
    "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad";

TEST(AxisFileKey, SpellingsRoundTripAndScaleToCode) {
  for (AxisKind a : kAllAxes) EXPECT_EQ(axis_from_file_key(file_key(a)), a) << file_key(a);
  EXPECT_STREQ(file_key(AxisKind::kZ), "z");
  EXPECT_STREQ(file_key(AxisKind::kYaw), "yaw_deg");
  EXPECT_FALSE(axis_from_file_key("yaw")) << "the code's name, not the file's";
  EXPECT_EQ(file_to_code(AxisKind::kY), 1.0);
  EXPECT_EQ(file_to_code(AxisKind::kRoll), 3.14159265358979323846 / 180.0) << "exactly deg2rad(1)";
}

TEST(Sha256, KnownVectorOfBytes) {
  EXPECT_EQ(sha256_hex("abc"), kAbcSha256);
}

TEST(Sha256, FileEqualsItsBytesAcrossReadBlocks) {
  const auto path =
      std::filesystem::temp_directory_path() / ("ypsrig_sha_" + std::to_string(::getpid()));
  { std::ofstream(path) << "abc"; }
  EXPECT_EQ(*sha256_file(path.string()), kAbcSha256);
  // Larger than one 64 KiB read block: the streamed digest equals the whole one.
  const std::string big(200'000, 'y');
  { std::ofstream(path, std::ios::binary) << big; }
  EXPECT_EQ(*sha256_file(path.string()), sha256_hex(big));
  std::filesystem::remove(path);
}

TEST(Sha256, MissingFileIsAnIoErrorNamingThePath) {
  const auto r = sha256_file("/nonexistent/ypsrig/no-such-file");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kIo);
  EXPECT_NE(r.error().message.find("/nonexistent/ypsrig/no-such-file"), std::string::npos);
}

TEST(Utc, IsoTimesRoundTrip) {
  EXPECT_EQ(iso_utc(1797062400123), "2026-12-12T08:00:00.123Z");
  EXPECT_EQ(parse_iso_utc("2026-12-12T08:00:00.123Z"), 1797062400123);
  EXPECT_EQ(parse_iso_utc("2026-12-12T08:00:00Z"), 1797062400000);
  EXPECT_EQ(iso_utc(-1), "1969-12-31T23:59:59.999Z");
  EXPECT_FALSE(parse_iso_utc("yesterday").has_value());
  EXPECT_FALSE(parse_iso_utc("2026-12-12T08:00:00+01:00").has_value());
}

TEST(Utc, NowIsIsoWithMilliseconds) {
  const std::string t = utc_now();
  ASSERT_EQ(t.size(), 24u) << t;
  EXPECT_EQ(t[4], '-');
  EXPECT_EQ(t[10], 'T');
  EXPECT_EQ(t[19], '.');
  EXPECT_EQ(t.back(), 'Z');
  EXPECT_TRUE(parse_iso_utc(t).has_value());
}

}  // namespace
}  // namespace ypsrig
