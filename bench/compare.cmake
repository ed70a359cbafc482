set(BENCH_DEPS sdtk::lab)
