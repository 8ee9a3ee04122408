# The out-of-tree example builds against the installed package and runs.
add_test(NAME custom_variant_out_of_tree
  COMMAND ${CMAKE_COMMAND}
    -DBUILD_DIR=${PROJECT_BINARY_DIR}
    -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
    -DWORK_DIR=${PROJECT_BINARY_DIR}/custom_variant_test
    -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/run_custom_variant.cmake.in)
set_tests_properties(custom_variant_out_of_tree PROPERTIES LABELS "unit;install"
  PASS_REGULAR_EXPRESSION "\nok\n")
