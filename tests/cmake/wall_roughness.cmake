# wall_roughness_end_to_end: the SI's wall-roughness scenes (ellipse walls with flowing discs,
# disc walls with flowing ellipses), drag-only and lubricated, through the shearjam command.
if(SHEARJAM_BUILD_APPS)
  add_test(NAME wall_roughness_end_to_end
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/wall_roughness_end_to_end.sh
                   $<TARGET_FILE:shearjam_app>)
  set_tests_properties(wall_roughness_end_to_end PROPERTIES LABELS "app;e2e" TIMEOUT 600)
endif()
