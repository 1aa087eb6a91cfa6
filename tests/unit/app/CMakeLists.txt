canopy_test(allocator_test SOURCES allocator_test.cpp LIBS canopy_cli)
canopy_test(host_load_test SOURCES host_load_test.cpp LIBS canopy_cli)
