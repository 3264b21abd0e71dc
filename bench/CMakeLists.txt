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
