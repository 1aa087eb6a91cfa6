canopy_test(context_gltest SOURCES context_gltest.cpp LIBS canopy_gl)
