#include "ypsrig/station/forwarder.hpp"

#include <iostream>

#include <fmt/format.h>

#include "ypsrig/results/push.hpp"

namespace ypsrig::station {

Forwarder::Forwarder(std::string journal_path, results::ServerUrl url,
                     std::chrono::milliseconds retry)
    : journal_path_(std::move(journal_path)), url_(std::move(url)), retry_(retry) {
  thread_ = std::thread([this] { loop(); });
}

Forwarder::~Forwarder() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

void Forwarder::kick() {
  {
    std::lock_guard lock(mutex_);
    kicked_ = true;
  }
  cv_.notify_all();
}

Forwarder::Status Forwarder::status() const {
  std::lock_guard lock(mutex_);
  return status_;
}

void Forwarder::loop() {
  std::unique_lock lock(mutex_);
  for (;;) {
    // After a failed push, try again every retry_ even without a new run.
    const auto due = [&] { return kicked_ || stopping_; };
    if (status_.last_error.empty())
      cv_.wait(lock, due);
    else if (!cv_.wait_for(lock, retry_, due))
      kicked_ = true;
    if (stopping_) return;
    kicked_ = false;
    lock.unlock();
    Status s;
    try {
      // Its own connection: the run's thread writes the journal meanwhile.
      auto journal = rig::journal::Journal::open(journal_path_);
      if (!journal) throw std::runtime_error(journal.error().describe());
      results::PushOptions o;
      o.attempts = 2;  // the next retry comes anyway
      const auto summary = results::push(*journal, url_, o);
      s.pushed = summary.inserted + summary.already_there;
      s.pending = summary.pending - s.pushed;
      if (summary.stopped) s.last_error = summary.stopped->message;
      std::cerr << fmt::format(
          "station: results: {} of {} run(s) pushed to {}{}\n", s.pushed, summary.pending,
          url_.redacted(),
          s.last_error.empty() ? "" : "; stopped: " + s.last_error + " (kept in the outbox)");
    } catch (const std::exception& e) {
      s.last_error = e.what();
      std::cerr << "station: results push: " << e.what() << " (kept in the outbox)\n";
    }
    lock.lock();
    status_.pushed += s.pushed;
    status_.pending = s.pending;
    status_.last_error = s.last_error;
  }
}

}  // namespace ypsrig::station
