# ypsrig::solver — the math. No I/O, no clock, no hardware.
file(GLOB YPSRIG_SOLVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(ypsrig_solver STATIC ${YPSRIG_SOLVER_SOURCES})
add_library(ypsrig::solver ALIAS ypsrig_solver)
target_include_directories(ypsrig_solver PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ypsrig_solver PUBLIC ypsrig::foundation Eigen3::Eigen Ceres::ceres PRIVATE Boost::headers
                                                                    ypsrig::build_flags)
