// Schema version 4 for the fleet results (rig/results): every run has a
// stable random UUID (older files get one on upgrade) and the outbox records
// which finished runs a results server acknowledged.
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <unistd.h>

#include <filesystem>
#include <regex>
#include <set>

#include "journal_dir_fixture.hpp"
#include "ypsrig/rig/journal/journal.hpp"

namespace ypsrig::rig::journal {
namespace {

namespace fs = std::filesystem;

const std::regex kUuidV4("^[0-9a-f]{8}-[0-9a-f]{4}-4[0-9a-f]{3}-[89ab][0-9a-f]{3}-[0-9a-f]{12}$");

class JournalOutbox : public ypsrig::testing::JournalDirFixture {};

RunIdentity identity(const std::string& serial) {
  RunIdentity id;
  id.procedure_name = "acc";
  id.serial = serial;
  id.station = "st-1";
  return id;
}

TEST_F(JournalOutbox, EveryRunGetsItsOwnVersion4Uuid) {
  auto j = Journal::open(db());
  ASSERT_TRUE(j) << j.error().describe();
  std::set<std::string> seen;
  constexpr int kRuns = 50;
  for (int k = 0; k < kRuns; ++k) ASSERT_TRUE(j->begin_run(identity("YPS-" + std::to_string(k))));
  auto runs = j->runs();
  ASSERT_TRUE(runs);
  for (const auto& r : *runs) {
    EXPECT_TRUE(std::regex_match(r.uuid, kUuidV4)) << r.uuid;
    seen.insert(r.uuid);
  }
  EXPECT_EQ(seen.size(), static_cast<std::size_t>(kRuns));
  // Stable: reading again (or reopening) gives the same UUID.
  auto again = Journal::open(db());
  ASSERT_TRUE(again);
  EXPECT_EQ(again->run(1)->uuid, (*runs)[0].uuid);
}

TEST_F(JournalOutbox, AVersion3FileGetsUuidsOnUpgrade) {
  {
    auto j = Journal::open(db());
    ASSERT_TRUE(j);
    ASSERT_TRUE(j->begin_run(identity("YPS-000001")));
    ASSERT_TRUE(j->begin_run(identity("YPS-000002")));
  }
  // Back to what version 3 wrote: no uuid column, no outbox.
  sqlite3* h = nullptr;
  ASSERT_EQ(sqlite3_open(db().c_str(), &h), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(h,
                         "DROP INDEX runs_uuid; ALTER TABLE runs DROP COLUMN uuid; DROP TABLE "
                         "outbox; UPDATE meta SET value='3' WHERE key='schema_version';",
                         nullptr, nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(h);
  auto j = Journal::open(db());
  ASSERT_TRUE(j) << j.error().describe();
  EXPECT_EQ(*j->schema_version(), kSchemaVersion);
  auto runs = j->runs();
  ASSERT_TRUE(runs);
  ASSERT_EQ(runs->size(), 2u);
  EXPECT_TRUE(std::regex_match((*runs)[0].uuid, kUuidV4)) << (*runs)[0].uuid;
  EXPECT_TRUE(std::regex_match((*runs)[1].uuid, kUuidV4)) << (*runs)[1].uuid;
  EXPECT_NE((*runs)[0].uuid, (*runs)[1].uuid);
  EXPECT_TRUE(j->not_acknowledged("h:5432/db")) << "the outbox exists after the upgrade";
}

TEST_F(JournalOutbox, OnlyFinishedUnacknowledgedRunsArePending) {
  auto j = Journal::open(db());
  ASSERT_TRUE(j);
  const RunId a = *j->begin_run(identity("A"));
  const RunId b = *j->begin_run(identity("B"));
  const RunId c = *j->begin_run(identity("C"));  // still running
  ASSERT_TRUE(j->finish_run(a, Outcome::kPass, ""));
  ASSERT_TRUE(j->finish_run(b, Outcome::kFail, ""));
  EXPECT_EQ(*j->not_acknowledged("s1"), (std::vector<RunId>{a, b}));
  ASSERT_TRUE(j->acknowledge(a, "s1"));
  ASSERT_TRUE(j->acknowledge(a, "s1")) << "twice is a no-op";
  EXPECT_EQ(*j->not_acknowledged("s1"), (std::vector<RunId>{b}));
  EXPECT_EQ(*j->not_acknowledged("s2"), (std::vector<RunId>{a, b})) << "per server";
  ASSERT_TRUE(j->finish_run(c, Outcome::kAborted, ""));
  EXPECT_EQ(*j->not_acknowledged("s1"), (std::vector<RunId>{b, c}));
}

}  // namespace
}  // namespace ypsrig::rig::journal
