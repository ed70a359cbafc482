set(BENCH_DEPS sdtk::synthesis sdtk::test_support)
