canopy_test(allocator_test SOURCES allocator_test.cpp LIBS canopy_cli)
