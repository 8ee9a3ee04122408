find_package(Boost 1.74 REQUIRED COMPONENTS program_options)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)
find_package(Git QUIET)
set(SHEARJAM_GIT_REVISION "unknown")
if(GIT_FOUND)
  execute_process(COMMAND ${GIT_EXECUTABLE} describe --always --dirty
                  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} OUTPUT_VARIABLE SHEARJAM_GIT_REVISION
                  OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  if(NOT SHEARJAM_GIT_REVISION)
    set(SHEARJAM_GIT_REVISION "unknown")
  endif()
endif()

file(GLOB app_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/shearjam/*.cpp)
add_executable(shearjam_app ${app_sources})
set_target_properties(shearjam_app PROPERTIES OUTPUT_NAME shearjam
                      RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
target_compile_definitions(shearjam_app PRIVATE
  SHEARJAM_VERSION="${PROJECT_VERSION}"
  SHEARJAM_GIT_REVISION="${SHEARJAM_GIT_REVISION}"
  SHEARJAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  SHEARJAM_INSTALL_DATADIR="${CMAKE_INSTALL_FULL_DATADIR}/shearjam")
target_link_libraries(shearjam_app PRIVATE shearjam::shearjam shearjam_warnings
                      Boost::program_options nlohmann_json::nlohmann_json Threads::Threads)
install(TARGETS shearjam_app RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES ${PROJECT_SOURCE_DIR}/scripts/plot_run.py ${PROJECT_SOURCE_DIR}/scripts/plot_phase_diagram.py
        DESTINATION ${CMAKE_INSTALL_DATADIR}/shearjam)
