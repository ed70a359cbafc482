set(BENCH_DEPS sdtk::synthesis sdtk::slicot nlohmann_json::nlohmann_json)
