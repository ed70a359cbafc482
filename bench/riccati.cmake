set(BENCH_DEPS sdtk::synthesis sdtk::test_support nlohmann_json::nlohmann_json)
