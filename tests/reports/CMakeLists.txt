# The HTML report in a real browser: headless Debian Chromium renders the
# report of a failing run (screenshot must not be blank) and prints it to PDF.
# Skips (never passes) when chromium is not installed.
find_package(ZLIB REQUIRED)
add_executable(test_reports_html test_html_chromium.cpp)
target_link_libraries(test_reports_html PRIVATE ypsrig::rig ZLIB::ZLIB GTest::gtest
                                                GTest::gtest_main ypsrig::build_flags)
target_compile_definitions(test_reports_html PRIVATE
  YPSRIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  YPSRIG_EXE="$<TARGET_FILE:ypsrig>")
add_dependencies(test_reports_html ypsrig)
gtest_discover_tests(test_reports_html PROPERTIES LABELS reports TIMEOUT 120
                     DISCOVERY_TIMEOUT 60)
