// main() of the emulated-USB tests: outside umockdev-wrapper there is no
// emulated device, so the whole run reports SKIPPED (exit code
// YPSRIG_USB_SKIP_CODE, ctest's SKIP_RETURN_CODE), never a pass. A filter
// that selects no test is a failure, so a renamed suite cannot pass silently.
#include <gtest/gtest.h>

#include <cstdio>

#include "umockdev_board.hpp"

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  if (!ypsrig::emulation::EmulatedUsbBus::in_mock_environment()) {
    std::printf("not running under umockdev-wrapper: emulated USB tests SKIPPED\n");
    return YPSRIG_USB_SKIP_CODE;
  }
  const int rc = RUN_ALL_TESTS();
  if (::testing::UnitTest::GetInstance()->test_to_run_count() == 0) {
    std::printf("no test matched the filter\n");
    return 1;
  }
  return rc;
}
