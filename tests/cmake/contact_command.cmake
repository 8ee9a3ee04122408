if(SHEARJAM_BUILD_APPS)
  add_test(NAME contact_command
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/contact_command_test.sh $<TARGET_FILE:shearjam_app>)
  set_tests_properties(contact_command PROPERTIES LABELS "app;geometry")
endif()
