// `ypsrig results ...` bad input without a server: exit 2, a message that
// says what is wrong, and never the password; an unreachable server: exit 3.
#include <gtest/gtest.h>

#include "fleet/pg_cluster.hpp"
#include "support/run_command.hpp"

namespace ypsrig::testing {
namespace {

const std::string kSecret = "hunter2pw";

TEST(ResultsCli, ABadUrlIsExit2WithoutThePassword) {
  for (const std::string& args :
       {"results query --from 'mysql://st:" + kSecret + "@h/db'",
        "results query --from 'postgresql://st:" + kSecret + "@h:99999/db'",
        "results spc --measurement x --from 'postgresql://st:" + kSecret + "@h/db?bad=1'",
        "results push --db /nonexistent.db --to 'postgresql://st:" + kSecret + "@h'"}) {
    const auto r = run_ypsrig(args);
    EXPECT_EQ(r.code, 2) << args << "\n" << r.output;
    EXPECT_NE(r.output.find("bad server URL"), std::string::npos) << r.output;
    EXPECT_EQ(r.output.find(kSecret), std::string::npos) << r.output;
  }
}

TEST(ResultsCli, ABadSinceIsExit2) {
  const auto r = run_ypsrig("results query --from postgresql://st@127.0.0.1/db --since 2026-13-45");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--since '2026-13-45' is not a date"), std::string::npos) << r.output;
}

TEST(ResultsCli, AnUnreachableServerIsExit3WithoutThePassword) {
  const int port = PgCluster::free_port();  // nobody listens there
  const auto r = run_ypsrig("results query --from 'postgresql://st:" + kSecret +
                            "@127.0.0.1:" + std::to_string(port) + "/db?connect_timeout=2'");
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("postgresql://st@127.0.0.1:" + std::to_string(port) + "/db"),
            std::string::npos)
      << r.output;
  EXPECT_EQ(r.output.find(kSecret), std::string::npos) << r.output;
}

}  // namespace
}  // namespace ypsrig::testing
