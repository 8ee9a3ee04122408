if(SHEARJAM_BUILD_APPS)
  add_test(NAME implicit_end_to_end
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/implicit_end_to_end.sh $<TARGET_FILE:shearjam_app>)
  set_tests_properties(implicit_end_to_end PROPERTIES LABELS "app;e2e" TIMEOUT 600)
endif()
