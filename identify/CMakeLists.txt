sdtk_part_packages(identify "Ceres 2.1")
sdtk_add_part(identify DEPS sdtk::model Ceres::ceres Eigen3::Eigen yaml-cpp fmt::fmt nlohmann_json::nlohmann_json)
