# ypsrig::reports — writers from the canonical run record.
file(GLOB_RECURSE YPSRIG_REPORTS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(YPSRIG_REPORTS_SOURCES)
  add_library(ypsrig_reports STATIC ${YPSRIG_REPORTS_SOURCES})
  add_library(ypsrig::reports ALIAS ypsrig_reports)
  target_include_directories(ypsrig_reports PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(ypsrig_reports PUBLIC ypsrig::foundation ypsrig::solver nlohmann_json::nlohmann_json
                                       PRIVATE ypsrig::build_flags PkgConfig::CAIRO)
endif()
