tg_library(tg_graph
  SOURCES graph.cpp evaluator.cpp memory.cpp node_cache.cpp quality.cpp decisions.cpp
  PUBLIC_DEPS tg_scene tg_data)
