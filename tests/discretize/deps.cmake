set(TEST_DEPS sdtk::discretize sdtk::test_support)
