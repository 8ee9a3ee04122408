find_package(Boost 1.74 REQUIRED COMPONENTS program_options)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)
# The git revision in meta.json and `shearjam info`: made at every build (apps/git_revision.cmake),
# once at configure time too so that the file exists for the first build.
set(git_revision_cpp ${CMAKE_CURRENT_BINARY_DIR}/git_revision.cpp)
set(git_revision_command ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
    -DOUTPUT=${git_revision_cpp} -P ${CMAKE_CURRENT_SOURCE_DIR}/git_revision.cmake)
execute_process(COMMAND ${git_revision_command})
add_custom_target(shearjam_git_revision COMMAND ${git_revision_command}
                  BYPRODUCTS ${git_revision_cpp} VERBATIM)

file(GLOB app_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/shearjam/*.cpp)
add_executable(shearjam_app ${app_sources} ${git_revision_cpp})
add_dependencies(shearjam_app shearjam_git_revision)
set_target_properties(shearjam_app PROPERTIES OUTPUT_NAME shearjam
                      RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
target_compile_definitions(shearjam_app PRIVATE
  SHEARJAM_VERSION="${PROJECT_VERSION}"
  SHEARJAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  SHEARJAM_INSTALL_DATADIR="${CMAKE_INSTALL_FULL_DATADIR}/shearjam")
target_link_libraries(shearjam_app PRIVATE shearjam::shearjam shearjam_warnings
                      Boost::program_options nlohmann_json::nlohmann_json Threads::Threads)
install(TARGETS shearjam_app RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES ${PROJECT_SOURCE_DIR}/scripts/plot_run.py ${PROJECT_SOURCE_DIR}/scripts/plot_phase_diagram.py
        DESTINATION ${CMAKE_INSTALL_DATADIR}/shearjam)
