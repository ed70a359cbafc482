sdtk_add_part(synthesis DEPS sdtk::model PkgConfig::LAPACKE ${LAPACK_LIBRARY} ${BLAS_LIBRARY}
              fmt::fmt Eigen3::Eigen PRIVATE_DEPS ${SDP_LIBRARY})
