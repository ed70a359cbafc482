sdtk_add_part(model DEPS Eigen3::Eigen yaml-cpp nlohmann_json::nlohmann_json fmt::fmt)
