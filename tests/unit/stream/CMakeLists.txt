# Unit tests of canopy_stream_core: pacing / flow control with a fake clock, rate and error
# budgets, config parsing, static-file resolution, Prometheus text. No sockets, no GL.
canopy_test(stream_pacing_test SOURCES pacing_test.cpp LIBS canopy_stream_core)
# Hub + Session shared by real threads (service / render / encoders); run under TSAN too.
canopy_test(stream_hub_test SOURCES hub_test.cpp LIBS canopy_stream_core)
canopy_test(stream_config_test SOURCES config_test.cpp http_util_test.cpp LIBS canopy_stream_core)
