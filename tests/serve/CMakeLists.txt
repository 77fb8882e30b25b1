# tests for src/serve (`theatergen serve`): answers equal the library's, the OpenAPI document,
# files with CORS and no way out of the folder, 400s for malformed requests, a bounded load test,
# and a subprocess stopped by SIGTERM.
tg_test(test_serve SOURCES test_serve.cpp test_serve_process.cpp test_serve_features.cpp test_serve_overlay.cpp serve_helpers.cpp DEPS tg_serve tg_query tg_synth tg_io)
add_dependencies(test_serve theatergen)
