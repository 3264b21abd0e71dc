# The operator station in a real browser (issue 16): `ypsrig station serve`
# on the sim rig, started by the test itself on a free 127.0.0.1 port with a
# temporary journal and stopped at its end, and the page driven in Debian's
# Chromium (headless) by playwright-core from npm (package-lock.json here;
# scripts/setup installs Node.js, Chromium and runs `npm ci`). Label
# `station`; it runs in every preset's full ctest, the ASan ones included.
# Screenshots of each view: ${CMAKE_CURRENT_BINARY_DIR}/screenshots/.
find_program(YPSRIG_NODE node)
if(NOT YPSRIG_NODE)
  message(WARNING "node not found: the station browser tests will fail (run scripts/setup)")
  set(YPSRIG_NODE node)
endif()
add_test(NAME station.browser
         COMMAND ${YPSRIG_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/run.mjs
         WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(station.browser PROPERTIES
  LABELS station TIMEOUT 400
  # The runs are real time on the sim rig; one browser suite at a time.
  RESOURCE_LOCK ypsrig_station_browser
  ENVIRONMENT "YPSRIG=$<TARGET_FILE:ypsrig>;STATION_SCREENSHOTS=${CMAKE_CURRENT_BINARY_DIR}/screenshots")
