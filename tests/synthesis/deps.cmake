set(TEST_DEPS sdtk::synthesis sdtk::slicot)
