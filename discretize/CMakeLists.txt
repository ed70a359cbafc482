sdtk_add_part(discretize DEPS sdtk::model sdtk::synthesis Eigen3::Eigen fmt::fmt)
