# ypsrig::foundation — what every module shares and none owns: Result/Error,
# SHA-256 digests, UTC timestamps, the stage axes and a stage position
# (axis.hpp). Depends on nothing of ours; the solver, drivers, reports and rig
# all link it.
file(GLOB YPSRIG_FOUNDATION_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(ypsrig_foundation STATIC ${YPSRIG_FOUNDATION_SOURCES})
add_library(ypsrig::foundation ALIAS ypsrig_foundation)
target_include_directories(ypsrig_foundation PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ypsrig_foundation PRIVATE OpenSSL::Crypto ypsrig::build_flags)
