include(GoogleTest)

# Unit test modules with threads of their own (the sim world shared by two
# threads, the journal); label `threads` with tests/modbus, tests/usb and
# tests/signals: the TSan build runs that label (scripts/test).
set(YPSRIG_THREADED_UNIT_TESTS drivers journal session)
# Everything label `threads` runs, and nothing else: the TSan phase of
# scripts/test builds this target (and ypsrig) instead of the whole tree.
add_custom_target(ypsrig_threaded_tests)

# Sanitizer options of tests run under umockdev-wrapper (its LD_PRELOAD):
# ASan must not reject libumockdev-preload for coming first in the link
# order, and a log_path (ASan's or UBSan's) crashes the preload at start, so
# their reports go to stderr here and fail the test by its exit code.
set(YPSRIG_UMOCKDEV_SANITIZER_ENV
    "ASAN_OPTIONS=set:verify_asan_link_order=0:detect_leaks=1"
    "UBSAN_OPTIONS=set:print_stacktrace=1:halt_on_error=1")

# One test executable per folder under tests/unit/ (mirrors the source tree),
# so a new test file needs no edit here.
file(GLOB YPSRIG_TEST_DIRS LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/unit/*)
foreach(dir ${YPSRIG_TEST_DIRS})
  if(IS_DIRECTORY ${dir})
    get_filename_component(module ${dir} NAME)
    file(GLOB sources CONFIGURE_DEPENDS ${dir}/*.cpp)
    if(sources)
      add_executable(test_${module} ${sources})
      target_include_directories(test_${module} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
      target_link_libraries(test_${module} PRIVATE ypsrig::rig GTest::gtest GTest::gmock
                                                   GTest::gtest_main ypsrig::build_flags)
      target_compile_definitions(test_${module} PRIVATE
        YPSRIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
        YPSRIG_EXE="$<TARGET_FILE:ypsrig>")
      add_dependencies(test_${module} ypsrig)
      gtest_discover_tests(test_${module} PROPERTIES LABELS unit
                           DISCOVERY_TIMEOUT 60)
      if(module IN_LIST YPSRIG_THREADED_UNIT_TESTS)
        add_dependencies(ypsrig_threaded_tests test_${module})
        # Label `threads` too (run under TSan). gtest_discover_tests cannot
        # pass two labels, so a script run after its list sets them.
        set(_labels ${CMAKE_CURRENT_BINARY_DIR}/threads_${module}.cmake)
        file(WRITE ${_labels} "if(test_${module}_TESTS)\n"
                              "  set_tests_properties(\${test_${module}_TESTS} PROPERTIES LABELS \"unit;threads\")\n"
                              "endif()\n")
        set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${_labels})
      endif()
    endif()
  endif()
endforeach()

# Further test groups (integration, emulated USB, procedures) add their own
# CMakeLists.txt in a folder here. tests/fuzz is built by the fuzz preset only.
file(GLOB YPSRIG_TEST_GROUPS LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(group ${YPSRIG_TEST_GROUPS})
  if(IS_DIRECTORY ${group} AND EXISTS ${group}/CMakeLists.txt AND NOT group MATCHES "/fuzz$")
    add_subdirectory(${group})
  endif()
endforeach()
