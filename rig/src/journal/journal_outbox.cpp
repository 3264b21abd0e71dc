#include "sqlite_db.hpp"

#include "ypsrig/foundation/utc.hpp"

#include <string>
#include <vector>

namespace ypsrig::rig::journal {

Result<std::vector<RunId>> Journal::not_acknowledged(const std::string& server) {
  auto& s = impl_->stmt(
      "SELECT id FROM runs WHERE outcome <> 'RUNNING' AND id NOT IN (SELECT run_id FROM outbox "
      "WHERE server=?) ORDER BY id");
  s.bind(server);
  std::vector<RunId> out;
  int rc;
  while ((rc = s.step()) == SQLITE_ROW) out.push_back(s.i64(0));
  if (rc != SQLITE_DONE) return fail(s.error());
  return out;
}

Result<void> Journal::acknowledge(RunId run, const std::string& server) {
  auto& s = impl_->stmt(
      "INSERT INTO outbox (run_id, server, acked_utc) VALUES (?,?,?) ON CONFLICT DO NOTHING");
  s.bind(run).bind(server).bind(utc_now());
  return impl_->done(s);
}

}  // namespace ypsrig::rig::journal
