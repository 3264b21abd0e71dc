// libFuzzer: the results server's URL (rig/results/server_url.hpp). Any bytes:
// no crash, a refusal's message is bounded, and an accepted URL's redacted()
// and outbox_key() do not depend on its password.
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
  // What is shown never depends on the password: the same URL with another
  // password shows the same text. (A substring search for the password in
  // the shown text has false positives: "stgresq" inside the scheme, or a
  // password that spans the database name and "?host=".)
  ypsrig::results::ServerUrl other = *u;
  other.password = u->password + "\x01";
  if (other.redacted() != u->redacted() || other.outbox_key() != u->outbox_key()) std::abort();
  return 0;
}
