// Which matrix-product backend the learner was built with, for benchmark
// output and logs: "openblas <version> <kernel>" (the kernel OpenBLAS picked
// for this CPU, e.g. Haswell = AVX2, Cooperlake/SkylakeX = AVX-512; the
// OPENBLAS_CORETYPE environment variable overrides it) or "eigen".
#pragma once

#include <string>

namespace freefloat::learner {

std::string matrix_backend();

// The learner splits work over its own threads; it asks OpenBLAS to stay
// single-threaded inside each call (no effect with the Eigen backend).
// Ddpg's constructor calls it.
void use_single_threaded_blas();

}  // namespace freefloat::learner
