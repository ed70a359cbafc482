# lab for the QBall-X4 designs (lab/qball_designs.h) the sampled-data tests run on.
set(TEST_DEPS sdtk::discretize sdtk::lab sdtk::test_support)
