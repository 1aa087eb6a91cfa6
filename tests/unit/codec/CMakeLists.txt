canopy_test(jpeg_test SOURCES jpeg_test.cpp LIBS canopy_codec)
