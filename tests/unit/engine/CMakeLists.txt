canopy_test(forest_test SOURCES forest_test.cpp LIBS canopy_forest)
