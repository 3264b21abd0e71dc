// The station's RunBackend on a real (or simulated) rig: each unit is one
// rig::RunSession (open → run → close: journal, identity, devices up, steps,
// teardown, record OUT/run-N.json, devices back to their safe state on every
// exit path). The serial and operator typed in the page answer the
// procedure's identity prompts; its other prompts are asked in the page
// (RunEvents::ask). Device status: each device configured once (read only)
// when the backend opens and after every run: up, or down with why.
//
// Thread safety: as RunBackend (backend.hpp); info() is guarded by a mutex.
#pragma once

#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "ypsrig/foundation/result.hpp"
#include "ypsrig/rig/engine/sequencer.hpp"
#include "ypsrig/station/backend.hpp"

namespace ypsrig::rig {
class RunSession;
}

namespace ypsrig::station {

struct RigBackendOptions {
  std::string rig;                      // rig file
  std::vector<std::string> procedures;  // procedure files (at least one)
  std::string calibration;              // "" = the rig file's, else the nominal sensor
  std::string out = "runs";             // records (and the journal by default)
  std::string db;                       // journal; "" = OUT/journal.db
  std::string station = "unknown";
  double sim_clock_scale = 0;  // sim rigs: real seconds per simulated second
};

class RigBackend final : public RunBackend {
 public:
  // Loads and validates the rig, the calibration and every procedure.
  // Errors: kInvalidArgument naming the file, line and field (bad input), or
  // two procedures with one name.
  static Result<std::unique_ptr<RigBackend>> open(const RigBackendOptions& options);
  ~RigBackend() override;

  StationInfo info() override;
  RunEnd run(const StartRequest& request, RunEvents& events) override;
  void terminate() override;
  void abort() override;

  // The journal file runs are recorded in.
  const std::string& journal_path() const { return journal_path_; }

 private:
  RigBackend(RigBackendOptions options, StationInfo info, std::string journal_path);
  void probe_devices();

  const RigBackendOptions options_;
  const std::string journal_path_;
  std::mutex mutex_;
  StationInfo info_;                                  // guarded by mutex_
  rig::RunSession* session_ = nullptr;                // the run going on; guarded by mutex_
  std::unique_ptr<rig::engine::RunControl> control_;  // stops before the session is open
};

}  // namespace ypsrig::station
