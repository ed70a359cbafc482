set(BENCH_DEPS sdtk::runtime)
