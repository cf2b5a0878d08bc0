// Elementwise kernels that are hot in an update get AVX-512 and AVX2 clones
// picked at load time (GCC target_clones), so the portable x86-64-v2 build
// does not leave 4x of vector width unused on the machines we run on.
#pragma once

// Not under ThreadSanitizer: it instruments the clones' load-time resolvers,
// which the dynamic loader runs before the sanitizer's runtime is up.
#if defined(__GNUC__) && defined(__x86_64__) && !defined(__clang__) && !defined(__AVX512F__) && \
    !defined(FREEFLOAT_NO_CLONES) && !defined(__SANITIZE_THREAD__)
#define FREEFLOAT_CLONES \
  __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#else
#define FREEFLOAT_CLONES
#endif
