set(BENCH_DEPS sdtk::synthesis sdtk::slicot)
