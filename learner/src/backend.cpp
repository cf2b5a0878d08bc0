#include "freefloat/learner/backend.hpp"

#ifdef FREEFLOAT_LEARNER_HAVE_OPENBLAS
#include <cblas.h>
#endif

namespace freefloat::learner {

std::string matrix_backend() {
#ifdef FREEFLOAT_LEARNER_HAVE_OPENBLAS
  // OPENBLAS_VERSION is " OpenBLAS 0.3.21 " (padded).
  return std::string("openblas") + (OPENBLAS_VERSION + 9) + openblas_get_corename();
#else
  return "eigen";
#endif
}

void use_single_threaded_blas() {
#ifdef FREEFLOAT_LEARNER_HAVE_OPENBLAS
  openblas_set_num_threads(1);
#endif
}

}  // namespace freefloat::learner
