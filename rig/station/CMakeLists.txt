# ypsrig::station — the operator station: an HTTP + WebSocket server
# (Boost.Beast) over the run API, and its web page (assets/, compiled in).
# Boost.Beast is header-only and slow to compile: it lives in src/server.cpp
# alone.
file(GLOB YPSRIG_STATION_ASSETS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/assets/*)
set(YPSRIG_STATION_ASSETS_CPP ${CMAKE_CURRENT_BINARY_DIR}/station_assets.cpp)
add_custom_command(
  OUTPUT ${YPSRIG_STATION_ASSETS_CPP}
  COMMAND ${CMAKE_COMMAND} -DOUT=${YPSRIG_STATION_ASSETS_CPP}
          -DDIR=${CMAKE_CURRENT_SOURCE_DIR}/assets -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_assets.cmake
  DEPENDS ${YPSRIG_STATION_ASSETS} ${CMAKE_CURRENT_SOURCE_DIR}/embed_assets.cmake
  COMMENT "Embedding the station's web assets")

file(GLOB YPSRIG_STATION_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(ypsrig_station STATIC ${YPSRIG_STATION_SOURCES} ${YPSRIG_STATION_ASSETS_CPP})
add_library(ypsrig::station ALIAS ypsrig_station)
target_include_directories(ypsrig_station PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ypsrig_station PUBLIC ypsrig_rig ypsrig_results nlohmann_json::nlohmann_json
                                            Boost::boost Threads::Threads OpenSSL::Crypto
                                     PRIVATE ypsrig::build_flags)
