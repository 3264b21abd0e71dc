# ypsrig::rig — the sequencer, configuration loaders, and the `ypsrig` command line.
file(GLOB_RECURSE YPSRIG_RIG_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(ypsrig_rig STATIC ${YPSRIG_RIG_SOURCES})
add_library(ypsrig::rig ALIAS ypsrig_rig)
target_include_directories(ypsrig_rig PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ypsrig_rig PUBLIC ypsrig::foundation ypsrig::solver yaml-cpp nlohmann_json::nlohmann_json
                                        SQLite::SQLite3 fmt::fmt spdlog::spdlog OpenSSL::Crypto
                                 PRIVATE ypsrig::build_flags)
# The run's identity records the software version (one file: the rest of the
# library does not rebuild when the version changes).
set_source_files_properties(src/session/run_session.cpp PROPERTIES
                            COMPILE_DEFINITIONS YPSRIG_VERSION="${PROJECT_VERSION}")
if(TARGET ypsrig::drivers)
  target_link_libraries(ypsrig_rig PUBLIC ypsrig::drivers)
endif()
if(TARGET ypsrig::reports)
  target_link_libraries(ypsrig_rig PUBLIC ypsrig::reports)
endif()

# Fleet results (rig/results): uses the journal and the record, used by the CLI.
add_subdirectory(results)
# The operator station (rig/station): the run API behind HTTP + WebSocket.
add_subdirectory(station)

file(GLOB YPSRIG_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp)
add_executable(ypsrig ${YPSRIG_CLI_SOURCES})
target_link_libraries(ypsrig PRIVATE ypsrig::rig ypsrig::results ypsrig::station CLI11::CLI11 ypsrig::build_flags)
target_compile_definitions(ypsrig PRIVATE YPSRIG_VERSION="${PROJECT_VERSION}")
