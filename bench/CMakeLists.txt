# Google Benchmark programs: one executable per bench/*.cpp (bench_<name>),
# and plain programs (paper_tables) that print results.
file(GLOB YPSRIG_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(src ${YPSRIG_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE ypsrig::rig benchmark::benchmark Boost::headers
                                        ypsrig::build_flags)
  # fixtures/ are read from the source tree (the benches run from anywhere).
  target_compile_definitions(${name} PRIVATE YPSRIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()
# The fleet bench: the results client and the tests' throwaway PostgreSQL cluster.
if(TARGET bench_fleet)
  target_link_libraries(bench_fleet PRIVATE ypsrig::results)
  target_include_directories(bench_fleet PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  file(GLOB _pg_initdb /usr/lib/postgresql/*/bin/initdb)
  if(_pg_initdb)
    list(GET _pg_initdb 0 _pg_initdb)
    get_filename_component(_pg_bin ${_pg_initdb} DIRECTORY)
    target_compile_definitions(bench_fleet PRIVATE YPSRIG_PG_BIN="${_pg_bin}"
                                                   YPSRIG_EXE="$<TARGET_FILE:ypsrig>")
  endif()
endif()
# The operator station's page load and event latency (a plain program).
if(TARGET station_latency)
  target_link_libraries(station_latency PRIVATE ypsrig::station)
  target_include_directories(station_latency PRIVATE ${PROJECT_SOURCE_DIR}/tests)
endif()
