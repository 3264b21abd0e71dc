// `ypsrig station serve --push URL`: the station's finished runs forwarded
// to the fleet results database (rig/results push) in the background, so a
// slow or absent server never holds up the next unit. Store and forward: the
// journal's outbox records what the server acknowledged, so a push that
// fails (server away) leaves the rest for the next one — after the next
// run, or every `retry` until it succeeds; nothing is lost and nothing is
// sent twice (push.hpp). Each push outcome is one line on stderr.
//
// Thread safety: kick() and status() from any thread. The destructor waits
// for a push under way (bounded by its connect timeout and attempts).
#pragma once

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <string>
#include <thread>

#include "ypsrig/results/server_url.hpp"

namespace ypsrig::station {

class Forwarder {
 public:
  struct Status {
    int pushed = 0;          // runs the server acknowledged since the station started
    int pending = 0;         // not acknowledged at the last push
    std::string last_error;  // of the last push; "" when it completed
  };

  Forwarder(std::string journal_path, results::ServerUrl url,
            std::chrono::milliseconds retry = std::chrono::seconds(30));
  ~Forwarder();
  Forwarder(const Forwarder&) = delete;
  Forwarder& operator=(const Forwarder&) = delete;

  // A run has ended: push now (in the background).
  void kick();
  Status status() const;

 private:
  void loop();

  const std::string journal_path_;
  const results::ServerUrl url_;
  const std::chrono::milliseconds retry_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  bool kicked_ = true;  // a first push at start: catches up with what an earlier session left
  bool stopping_ = false;
  Status status_;
  std::thread thread_;
};

}  // namespace ypsrig::station
