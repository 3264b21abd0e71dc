// The station's web page (rig/station/assets/), compiled into the binary by
// CMake (embed_assets.cmake): an installed ypsrig needs no asset tree and the
// page loads nothing from outside (a factory network has no internet).
#pragma once

#include <string_view>

namespace ypsrig::station {

struct Asset {
  std::string_view name;          // file name in rig/station/assets/, e.g. "app.js"
  std::string_view content_type;  // from the file's extension
  std::string_view body;
};

// The asset called `name`; nullptr when there is none.
const Asset* find_asset(std::string_view name);

}  // namespace ypsrig::station
