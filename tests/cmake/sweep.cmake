# shearjam sweep / collect (tests/sweep_engines_test.sh), one test per engine. The parallel and
# slurm tests install GNU parallel or Slurm + munge with apt-get when missing (as root), start
# what they need themselves and compare the merged results with the local engine's bit for bit;
# when that is impossible they exit 77 and ctest reports them skipped with the reason.
if(SHEARJAM_BUILD_APPS)
  foreach(engine local parallel slurm)
    add_test(NAME sweep_${engine}
             COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/sweep_engines_test.sh
                     $<TARGET_FILE:shearjam_app> ${engine})
    set_tests_properties(sweep_${engine} PROPERTIES LABELS "app;sweep" SKIP_RETURN_CODE 77
                         TIMEOUT 600)
  endforeach()
  # apt-get and the dpkg lock: one installing test at a time.
  set_tests_properties(sweep_parallel sweep_slurm PROPERTIES RESOURCE_LOCK apt)
endif()
