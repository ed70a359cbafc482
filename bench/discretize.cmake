set(BENCH_DEPS sdtk::discretize)
