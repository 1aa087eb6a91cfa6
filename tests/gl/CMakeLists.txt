canopy_test(context_gltest SOURCES context_gltest.cpp LIBS canopy_gl)
canopy_test(render_gltest SOURCES render_gltest.cpp LIBS canopy_engine canopy_image TIMEOUT 300)
