# reproduction_analysis: scripts/analyse_reproduction.py on a synthetic sweep with known phi_c,
# Z_c, verdicts and reversal observables (tests/reproduction_analysis_check.py). Uses the same
# system python3 as the plot_script test; reports skipped (exit 77) without numpy/matplotlib.
add_test(NAME reproduction_analysis
         COMMAND ${SHEARJAM_PLOT_PYTHON} ${PROJECT_SOURCE_DIR}/tests/reproduction_analysis_check.py
                 ${PROJECT_SOURCE_DIR}/scripts/analyse_reproduction.py)
set_tests_properties(reproduction_analysis PROPERTIES LABELS "unit;app" SKIP_RETURN_CODE 77
                                                      TIMEOUT 300)
