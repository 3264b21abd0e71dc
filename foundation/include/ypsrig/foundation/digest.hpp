// SHA-256 digests for traceability: the record names every input file (rig,
// procedure, calibration, points) by the digest of its bytes.
//
// Contract: digests are 64 lower-case hex digits. A file that cannot be
// opened or read is an Error (kIo) naming the path; nothing throws.
#pragma once

#include <string>
#include <string_view>

#include "ypsrig/foundation/result.hpp"

namespace ypsrig {

// SHA-256 of `bytes`.
std::string sha256_hex(std::string_view bytes);

// SHA-256 of the file's bytes, read in 64 KiB blocks (memory stays flat for
// a large attachment).
Result<std::string> sha256_file(const std::string& path);

}  // namespace ypsrig
