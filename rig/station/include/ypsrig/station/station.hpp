// The operator station's state and commands (notes: station-api.md), free of
// any network code: the HTTP/WebSocket server (server.hpp) and the unit tests
// drive it alike.
//
// One station = one rig = one run at a time. start() checks the request
// (procedure offered, serial matching its pattern, operator text acceptable)
// and runs the unit on a worker thread of its own through the RunBackend;
// the backend's events update the state, and every change bumps seq() and
// calls the change hook (the server coalesces the pushes). The verdict is
// kept until the next start. History and artifacts are read from the journal
// file (read-only, a fresh connection per call: the run writes it meanwhile).
//
// Thread safety: every public method may be called from any thread; the
// state is guarded by one mutex. The change hook is called with no lock
// held, from the thread that made the change; it must not block.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <thread>

#include <nlohmann/json.hpp>

#include "ypsrig/station/backend.hpp"

namespace ypsrig::station {

struct StationOptions {
  std::string station_id = "unknown";
  std::string version;       // the software's, shown in the page
  std::string journal_path;  // history and artifacts ("" = none)
  bool auth_required = false;
  std::size_t history_size = 20;  // runs in state.history, newest first
  // Most error points the state carries (a long run keeps its last ones):
  // bounds the document every viewer gets on each change.
  std::size_t max_error_points = 2000;
  // Called on the run's thread after each run has ended and its verdict is
  // shown (e.g. Forwarder::kick); must not throw.
  std::function<void()> on_run_end;
};

// The answer to a command: HTTP status and JSON body.
struct CommandResult {
  int status = 200;
  nlohmann::json body;
};

// A rendered artifact of a journal run.
struct Artifact {
  std::string content_type;
  std::string body;
};

class Station {
 public:
  // `backend` must outlive the Station. Reads the history at once.
  Station(RunBackend& backend, StationOptions options);
  // A run still going on is stopped (terminate: teardown runs) and waited for.
  ~Station();
  Station(const Station&) = delete;
  Station& operator=(const Station&) = delete;

  // The state document and its sequence number (bumped by every change).
  nlohmann::json state() const;
  std::uint64_t seq() const;
  // Set before serving; called after every change.
  void set_change_hook(std::function<void()> hook);
  // The per-start random token every state-changing request must echo.
  const std::string& csrf() const { return csrf_; }

  // station-api.md "Commands": the body is already parsed JSON.
  CommandResult start(const nlohmann::json& body);
  CommandResult stop();
  CommandResult abort(const nlohmann::json& body);
  CommandResult answer(const nlohmann::json& body);

  // `name`: report.html, record.json, junit.xml or certificate.pdf of run
  // `run` of the journal; nullopt for anything else (unknown run or name, no
  // journal, a run whose record does not load).
  std::optional<Artifact> artifact(std::int64_t run, std::string_view name) const;

  // Blocks until no run goes on (tests, shutdown).
  void wait_idle();

 private:
  struct State;
  class Events;
  void changed();
  void refresh_history();
  void worker(StartRequest request);

  RunBackend& backend_;
  const StationOptions options_;
  const std::string csrf_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;  // prompt answered, stop requested, run ended
  std::unique_ptr<State> state_;
  std::function<void()> hook_;
  std::thread worker_;
};

}  // namespace ypsrig::station
