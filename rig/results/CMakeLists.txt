# ypsrig::results — fleet results: a station's finished runs pushed from its
# journal to PostgreSQL (libpq), queried back, and SPC over a measurand.
# SCHEMA.md documents the server's schema, indexes and roles.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBPQ REQUIRED IMPORTED_TARGET libpq)

file(GLOB YPSRIG_RESULTS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(ypsrig_results STATIC ${YPSRIG_RESULTS_SOURCES})
add_library(ypsrig::results ALIAS ypsrig_results)
target_include_directories(ypsrig_results PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ypsrig_results PUBLIC ypsrig_rig PkgConfig::LIBPQ nlohmann_json::nlohmann_json
                                            fmt::fmt
                                     PRIVATE ypsrig::build_flags)
