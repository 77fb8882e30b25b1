tg_test(test_core SOURCES test_core.cpp test_parallel.cpp test_publish.cpp DEPS tg_core)
