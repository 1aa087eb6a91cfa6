canopy_test(image_test SOURCES image_test.cpp LIBS canopy_image)
