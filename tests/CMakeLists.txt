find_package(GTest REQUIRED)

# One executable per tests/*_test.cpp; a file may set its ctest labels in a first-line comment
# "// labels: stability slow".
file(GLOB test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
foreach(src IN LISTS test_sources)
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE shearjam::shearjam shearjam_warnings GTest::gtest_main)
  file(STRINGS ${src} first_line LIMIT_COUNT 1)
  set(labels unit)
  if(first_line MATCHES "^// labels: (.*)$")
    string(REPLACE " " ";" labels "${CMAKE_MATCH_1}")
  endif()
  # One ctest entry per executable (gtest_discover_tests cannot carry a list of labels).
  add_test(NAME ${name} COMMAND ${name} --gtest_color=no)
  set_tests_properties(${name} PROPERTIES LABELS "${labels}")
endforeach()

# Script-driven tests (app end to end, out-of-tree example): tests/*.cmake register themselves.
file(GLOB test_scripts CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmake/*.cmake)
foreach(script IN LISTS test_scripts)
  include(${script})
endforeach()
