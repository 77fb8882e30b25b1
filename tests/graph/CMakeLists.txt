tg_test(test_graph SOURCES test_graph.cpp test_quality.cpp DEPS tg_graph)
tg_test(test_codec SOURCES test_codec.cpp DEPS tg_data)
