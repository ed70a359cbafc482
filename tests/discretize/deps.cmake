set(TEST_DEPS sdtk::discretize sdtk::slicot)
