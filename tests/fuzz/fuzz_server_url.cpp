// libFuzzer: the results server's URL (rig/results/server_url.hpp). Any bytes:
// no crash, a refusal's message is bounded, and an accepted URL's password
// never shows in redacted() or outbox_key().
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "ypsrig/results/server_url.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  auto u = ypsrig::results::parse_server_url(text);
  if (!u) {
    if (u.error().message.size() > 400) std::abort();
    return 0;
  }
  const auto& pw = u->password;
  // Only a password that cannot appear by itself in what is shown: the parts
  // and the fixed text around them (e.g. host "db.xsecret:543" and port for
  // password "secret:543", or password "stgresq" inside the scheme).
  const std::string shown = "postgresql://" + u->user + "@" + u->host + ":" +
                            std::to_string(u->port) + "/" + u->dbname + "?host=";
  const bool distinct = pw.size() >= 6 && shown.find(pw) == std::string::npos;
  if (distinct) {
    bool in_params = false;
    for (const auto& [k, v] : u->params) in_params = in_params || v.find(pw) != std::string::npos;
    if (!in_params && (u->redacted().find(pw) != std::string::npos ||
                       u->outbox_key().find(pw) != std::string::npos))
      std::abort();
  }
  return 0;
}
