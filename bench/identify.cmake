set(BENCH_DEPS sdtk::identify)
