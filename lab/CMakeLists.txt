# The flight lab's controller designs (the cascade of thesis section 5.6): above model,
# synthesis and discretize, below apps; the runtime does not depend on it (it flies files).
sdtk_add_part(lab DEPS sdtk::model sdtk::synthesis sdtk::discretize Eigen3::Eigen fmt::fmt)
