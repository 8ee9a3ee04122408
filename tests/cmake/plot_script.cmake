# plot_script: scripts/plot_run.py draws every figure of a synthetic run directory, and refuses a
# directory without realization data (tests/plot_script_check.py). It needs the system python3
# with matplotlib and numpy; without them the test is registered but reports "skipped" (exit 77).
set(SHEARJAM_PLOT_PYTHON /usr/bin/python3 CACHE FILEPATH
    "python3 that runs scripts/plot_run.py in the plot_script test (needs matplotlib, numpy)")
set(plot_script_check ${PROJECT_SOURCE_DIR}/tests/plot_script_check.py)
set(plot_script ${PROJECT_SOURCE_DIR}/scripts/plot_run.py)

set(plot_script_has_matplotlib FALSE)
if(EXISTS ${SHEARJAM_PLOT_PYTHON})
  execute_process(
    COMMAND ${SHEARJAM_PLOT_PYTHON} -c "import matplotlib, numpy"
    RESULT_VARIABLE plot_script_import_rc
    OUTPUT_QUIET ERROR_QUIET)
  if(plot_script_import_rc EQUAL 0)
    set(plot_script_has_matplotlib TRUE)
  endif()
endif()

if(plot_script_has_matplotlib)
  add_test(NAME plot_script
           COMMAND ${SHEARJAM_PLOT_PYTHON} ${plot_script_check} ${plot_script})
else()
  message(STATUS "plot_script test: ${SHEARJAM_PLOT_PYTHON} cannot import matplotlib/numpy; "
                 "the test will report skipped")
  # Reports skipped (never a silent pass): the check script exits 77 when the import fails.
  if(EXISTS ${SHEARJAM_PLOT_PYTHON})
    add_test(NAME plot_script
             COMMAND ${SHEARJAM_PLOT_PYTHON} ${plot_script_check} ${plot_script})
  else()
    add_test(NAME plot_script
             COMMAND ${CMAKE_COMMAND} -E echo
                     "plot_script: skipped: ${SHEARJAM_PLOT_PYTHON} not found")
    # A plain exit 0 would pass: make it skip whatever the command prints.
    set_tests_properties(plot_script PROPERTIES SKIP_REGULAR_EXPRESSION "skipped:")
  endif()
endif()
set_tests_properties(plot_script PROPERTIES LABELS "unit;app" SKIP_RETURN_CODE 77 TIMEOUT 300)
