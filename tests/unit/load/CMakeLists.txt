# Unit tests for canopy-load (tests/load/): statistics, CLI, path scripting, report, and the
# client loop against an in-process fake server (no GL).
# Configured before tests/load/ (which defines canopy_load): skip on the same condition it does.
foreach(_dep canopy_protocol canopy_scene canopy_codec canopy_image)
  if(NOT TARGET ${_dep})
    return()
  endif()
endforeach()
canopy_test(load_stats_test SOURCES stats_test.cpp LIBS canopy_load)
canopy_test(load_options_test SOURCES options_test.cpp LIBS canopy_load)
canopy_test(load_script_test SOURCES script_test.cpp LIBS canopy_load)
canopy_test(load_report_test SOURCES report_test.cpp LIBS canopy_load)

pkg_check_modules(LWS_TEST REQUIRED IMPORTED_TARGET libwebsockets)
canopy_test(load_runner_test SOURCES runner_test.cpp fake_server.cpp
            LIBS canopy_load canopy_codec PkgConfig::LWS_TEST TIMEOUT 120)
