# Fleet results (issue 17, rig/results):
#  - test_fleet_unit: the URL parser (hostile input), the SPC arithmetic and
#    the CLI's bad-input paths; no server (label unit);
#  - test_fleet: against a real PostgreSQL server that the test binary starts
#    itself (pg_cluster.hpp: initdb into a temporary directory, 127.0.0.1 on a
#    free port, as `nobody` when run as root) and stops; one ctest entry
#    (fleet.server, label fleet) so the cluster is started once. Without
#    PostgreSQL's server binaries it reports SKIPPED (77), never passed.
set(YPSRIG_FLEET_SKIP_CODE 77)
# Debian keeps the server's binaries off PATH, in /usr/lib/postgresql/VERSION/bin.
file(GLOB YPSRIG_PG_BIN_DIRS LIST_DIRECTORIES true /usr/lib/postgresql/*/bin)
find_program(YPSRIG_INITDB initdb HINTS ${YPSRIG_PG_BIN_DIRS})

add_executable(test_fleet_unit test_server_url.cpp test_spc.cpp test_results_cli.cpp)
target_include_directories(test_fleet_unit PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(test_fleet_unit PRIVATE ypsrig::results GTest::gtest GTest::gtest_main
                                              ypsrig::build_flags)
target_compile_definitions(test_fleet_unit PRIVATE YPSRIG_EXE="$<TARGET_FILE:ypsrig>")
add_dependencies(test_fleet_unit ypsrig)
gtest_discover_tests(test_fleet_unit PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)

add_executable(test_fleet test_fleet_server.cpp)
target_include_directories(test_fleet PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(test_fleet PRIVATE ypsrig::results ypsrig::station GTest::gtest
                                         ypsrig::build_flags)
target_compile_definitions(test_fleet PRIVATE
  YPSRIG_EXE="$<TARGET_FILE:ypsrig>"
  YPSRIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  YPSRIG_FLEET_SKIP_CODE=${YPSRIG_FLEET_SKIP_CODE})
if(YPSRIG_INITDB)
  get_filename_component(YPSRIG_PG_BIN ${YPSRIG_INITDB} DIRECTORY)
  target_compile_definitions(test_fleet PRIVATE YPSRIG_PG_BIN="${YPSRIG_PG_BIN}")
endif()
add_dependencies(test_fleet ypsrig)
add_test(NAME fleet.server COMMAND test_fleet)
set_tests_properties(fleet.server PROPERTIES
  LABELS fleet SKIP_RETURN_CODE ${YPSRIG_FLEET_SKIP_CODE} TIMEOUT 300)
