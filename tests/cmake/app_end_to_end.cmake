if(SHEARJAM_BUILD_APPS)
  add_test(NAME app_end_to_end
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/app_end_to_end.sh $<TARGET_FILE:shearjam_app>)
  set_tests_properties(app_end_to_end PROPERTIES LABELS "app;e2e" TIMEOUT 600)
endif()
