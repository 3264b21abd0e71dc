// libFuzzer: the operator station's request handling (rig/station): any
// bytes parsed as one HTTP request with the server's limits and answered by
// the Api over a Station with a fake rig (tests/station_server). "@CSRF@" in
// the input is replaced by the station's CSRF token, so the corpus reaches
// the commands. Oracle: no crash; every answer carries the CSP and nosniff
// headers and a status the API documents; nothing but the four commands
// (and only with the token) starts a run; a run starts only from a request
// naming /api/start.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <set>
#include <string>

#include "../station_server/fake_backend.hpp"
#include "ypsrig/station/api.hpp"
#include "ypsrig/station/server.hpp"

namespace {

using namespace ypsrig::station;

struct Harness {
  Harness()
      : journal((std::filesystem::temp_directory_path() /
                 ("ypsrig-fuzz-station-" + std::to_string(::getpid()) + ".db"))
                    .string()),
        backend(journal),
        station(backend,
                [&] {
                  StationOptions o;
                  o.journal_path = journal;
                  return o;
                }()),
        api(station, {.token = "", .allowed_hosts = {"127.0.0.1:8080"}}) {
    backend.poses = 1;
  }
  ~Harness() {
    station.wait_idle();
    for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(journal + suffix);
  }
  std::string journal;
  testing::FakeBackend backend;
  Station station;
  Api api;
};

bool has(const HttpResponse& r, const std::string& name) {
  for (const auto& h : r.headers)
    if (h.first == name) return true;
  return false;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static Harness h;
  std::string bytes(reinterpret_cast<const char*>(data), size);
  for (std::size_t at; (at = bytes.find("@CSRF@")) != std::string::npos;)
    bytes.replace(at, 6, h.station.csrf());
  const int runs_before = h.backend.runs;
  const HttpResponse r = answer_raw_request(h.api, bytes);
  static const std::set<int> kDocumented = {101, 200, 202, 400, 401, 403, 404, 405,
                                            409, 413, 415, 426, 429, 431, 503};
  if (!kDocumented.count(r.status)) std::abort();
  if (!has(r, "Content-Security-Policy") || !has(r, "X-Content-Type-Options")) std::abort();
  h.station.wait_idle();
  if (h.backend.runs != runs_before &&
      (r.status != 202 || bytes.find("/api/start") == std::string::npos))
    std::abort();
  return 0;
}
