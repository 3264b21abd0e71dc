// The results server's URL (server_url.hpp): what is accepted, and hostile
// input — every bad URL is refused with a message that names what is wrong
// and never contains the password.
#include <gtest/gtest.h>

#include <random>

#include "ypsrig/results/server_url.hpp"

namespace ypsrig::results {
namespace {

TEST(ServerUrl, TheContractsForm) {
  auto u = parse_server_url("postgresql://station1@db.example.com:6543/ypsrig");
  ASSERT_TRUE(u) << u.error().message;
  EXPECT_EQ(u->user, "station1");
  EXPECT_EQ(u->host, "db.example.com");
  EXPECT_EQ(u->port, 6543);
  EXPECT_EQ(u->dbname, "ypsrig");
  EXPECT_EQ(u->redacted(), "postgresql://station1@db.example.com:6543/ypsrig");
  EXPECT_EQ(u->outbox_key(), "db.example.com:6543/ypsrig");
}

TEST(ServerUrl, DefaultsEscapesIpv6AndSockets) {
  auto u = parse_server_url("postgres://st%40line3@[::1]/results%2Da?sslmode=require");
  ASSERT_TRUE(u) << u.error().message;
  EXPECT_EQ(u->user, "st@line3");
  EXPECT_EQ(u->host, "[::1]");
  EXPECT_EQ(u->port, 5432);
  EXPECT_EQ(u->dbname, "results-a");
  EXPECT_EQ(u->params.at("sslmode"), "require");
  auto s = parse_server_url("postgresql://st@/db?host=%2Fvar%2Frun%2Fpostgresql");
  ASSERT_TRUE(s) << s.error().message;
  EXPECT_EQ(s->params.at("host"), "/var/run/postgresql");
  EXPECT_EQ(s->outbox_key(), "/var/run/postgresql:5432/db");
}

TEST(ServerUrl, APasswordIsKeptButNeverShown) {
  auto u = parse_server_url("postgresql://st:s3cr%3At@h:5432/db");
  ASSERT_TRUE(u) << u.error().message;
  EXPECT_EQ(u->password, "s3cr:t");
  EXPECT_EQ(u->redacted().find("s3cr"), std::string::npos);
  EXPECT_EQ(u->outbox_key().find("s3cr"), std::string::npos);
}

struct Bad {
  const char* url;
  const char* says;  // a part of the message
};

TEST(ServerUrl, BadUrlsNameWhatIsWrong) {
  const Bad cases[] = {
      {"", "no postgresql:// scheme"},
      {"mysql://u@h/db", "scheme 'mysql'"},
      {"postgresql://u@h", "no /DB"},
      {"postgresql://h:5432/db", "no USER@"},
      {"postgresql://@h/db", "empty USER"},
      {"postgresql://u@h:0/db", "PORT '0'"},
      {"postgresql://u@h:65536/db", "PORT '65536'"},
      {"postgresql://u@h:54x/db", "PORT is not a number"},
      {"postgresql://u@h:/db", "PORT is not a number"},
      {"postgresql://u@h:x1/db", "PORT is not a number"},
      {"postgresql://u@h/", "an empty DB"},
      {"postgresql://u@h/a/b", "a '/' in DB"},
      {"postgresql://u@h/db%zz", "bad %-escape in DB"},
      {"postgresql://u@ho$t/db", "HOST is not a host name"},
      {"postgresql://u@h/db?foo=1", "unknown parameter 'foo'"},
      {"postgresql://u@h/db?sslmode", "not KEY=VALUE"},
      {"postgresql://u@h/db?Secret=1", "unknown parameter (accepted"},
      {"st:pw@h/db://x", "no postgresql:// scheme"},
      {"postgresql://u@h/db?password=x", "a password parameter"},
      {"postgresql://u@/db", "empty HOST"},
      {"postgresql://u@h/d b", "space or control"},
      {"postgresql://u%00x@h/db", "USER"},
  };
  for (const auto& c : cases) {
    auto u = parse_server_url(c.url);
    ASSERT_FALSE(u) << c.url;
    EXPECT_EQ(u.error().code, ErrorCode::kInvalidArgument) << c.url;
    EXPECT_NE(u.error().message.find(c.says), std::string::npos)
        << c.url << " -> " << u.error().message;
    EXPECT_NE(u.error().message.find("expected postgresql://USER@HOST:PORT/DB"), std::string::npos);
  }
}

// Hostile input: random mutations of URLs that carry a password. Whatever
// comes out, a refusal never repeats the password, and an acceptance never
// shows it in redacted() or outbox_key().
TEST(ServerUrl, MutatedUrlsNeverLeakThePassword) {
  const std::string kSecret = "Zq9secretXw";
  const std::vector<std::string> seeds = {
      "postgresql://st:" + kSecret + "@h:5432/db",
      "postgresql://st:" + kSecret + "@@h/db?sslmode=disable",
      "postgres://st:" + kSecret + "@[::1]:1/x?host=/tmp",
  };
  const std::string alphabet =
      ":/@?&=%[]#$ \t\n\x01\xff"
      "09azAZ.-_";
  std::mt19937 rng(17);  // seeded: the same hostile set every run
  constexpr int kCases = 20000;
  int refused = 0;
  for (int k = 0; k < kCases; ++k) {
    std::string s = seeds[static_cast<std::size_t>(k) % seeds.size()];
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int e = 0; e < edits && !s.empty(); ++e) {
      const std::size_t at = rng() % s.size();
      const char c = alphabet[rng() % alphabet.size()];
      switch (rng() % 3) {
        case 0:
          s[at] = c;
          break;
        case 1:
          s.insert(s.begin() + static_cast<std::ptrdiff_t>(at), c);
          break;
        default:
          s.erase(at, 1);
      }
    }
    auto u = parse_server_url(s);
    if (!u) {
      ++refused;
      EXPECT_EQ(u.error().message.find(kSecret.substr(0, 6)), std::string::npos) << s;
      EXPECT_EQ(u.error().message.find(kSecret.substr(5)), std::string::npos) << s;
    } else if (u->password.size() >= 6 && u->user.find(u->password) == std::string::npos) {
      // (A mutation may turn the secret into part of the user name: that
      // one is not a password any more.)
      EXPECT_EQ(u->redacted().find(u->password), std::string::npos) << s;
      EXPECT_EQ(u->outbox_key().find(u->password), std::string::npos) << s;
    }
  }
  EXPECT_GT(refused, kCases / 10) << "the mutations do reach the error paths";
}

TEST(ServerUrl, HugeInputIsRefusedWithABoundedMessage) {
  const std::string huge = "postgresql://u@h/" + std::string(1 << 20, 'd');
  auto u = parse_server_url(huge);
  ASSERT_FALSE(u);
  EXPECT_LT(u.error().message.size(), 200u);
}

}  // namespace
}  // namespace ypsrig::results
