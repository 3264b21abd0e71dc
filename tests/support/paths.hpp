// Files of the source tree the tests read, from YPSRIG_SOURCE_DIR (defined
// for every test target by tests/CMakeLists.txt). One copy: the test files of
// one executable are compiled as one unit in the CI presets (unity builds),
// where two file-local copies of a name collide.
#pragma once

#include <string>

namespace ypsrig::test {

inline const std::string kSourceDir = YPSRIG_SOURCE_DIR;
inline const std::string kPaperSensorFile = kSourceDir + "/fixtures/sensors/yps-paper.yaml";
inline const std::string kAsBuiltCalibrationFile =
    kSourceDir + "/fixtures/calibration/yps-as-built-physical.yaml";

}  // namespace ypsrig::test
