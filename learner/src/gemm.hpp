// Column-major GEMM, C = alpha * op(A) * op(B) + beta * C, on raw pointers
// with leading dimensions (so sub-blocks of the batch can be addressed),
// dispatched to OpenBLAS when the build found it and to Eigen otherwise.
#pragma once

#include <Eigen/Core>

#ifdef FREEFLOAT_LEARNER_HAVE_OPENBLAS
#include <cblas.h>
#endif

#include <string>

namespace freefloat::learner::detail {

template <typename S>
void gemm_eigen(bool ta, bool tb, int m, int n, int k, S alpha, const S* a, int lda, const S* b,
                int ldb, S beta, S* c, int ldc) {
  using M = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;
  using CMap = Eigen::Map<const M, Eigen::Unaligned, Eigen::OuterStride<>>;
  Eigen::Map<M, Eigen::Unaligned, Eigen::OuterStride<>> cm(c, m, n, Eigen::OuterStride<>(ldc));
  if (beta == S(0)) {
    cm.setZero();
  } else if (beta != S(1)) {
    cm *= beta;
  }
  const CMap am(a, ta ? k : m, ta ? m : k, Eigen::OuterStride<>(lda));
  const CMap bm(b, tb ? n : k, tb ? k : n, Eigen::OuterStride<>(ldb));
  if (!ta && !tb) cm.noalias() += alpha * am * bm;
  if (ta && !tb) cm.noalias() += alpha * am.transpose() * bm;
  if (!ta && tb) cm.noalias() += alpha * am * bm.transpose();
  if (ta && tb) cm.noalias() += alpha * am.transpose() * bm.transpose();
}

inline void gemm(bool ta, bool tb, int m, int n, int k, float alpha, const float* a, int lda,
                 const float* b, int ldb, float beta, float* c, int ldc) {
  if (m == 0 || n == 0) return;
#ifdef FREEFLOAT_LEARNER_HAVE_OPENBLAS
  cblas_sgemm(CblasColMajor, ta ? CblasTrans : CblasNoTrans, tb ? CblasTrans : CblasNoTrans, m, n,
              k, alpha, a, lda, b, ldb, beta, c, ldc);
#else
  gemm_eigen(ta, tb, m, n, k, alpha, a, lda, b, ldb, beta, c, ldc);
#endif
}

inline void gemm(bool ta, bool tb, int m, int n, int k, double alpha, const double* a, int lda,
                 const double* b, int ldb, double beta, double* c, int ldc) {
  if (m == 0 || n == 0) return;
#ifdef FREEFLOAT_LEARNER_HAVE_OPENBLAS
  cblas_dgemm(CblasColMajor, ta ? CblasTrans : CblasNoTrans, tb ? CblasTrans : CblasNoTrans, m, n,
              k, alpha, a, lda, b, ldb, beta, c, ldc);
#else
  gemm_eigen(ta, tb, m, n, k, alpha, a, lda, b, ldb, beta, c, ldc);
#endif
}

}  // namespace freefloat::learner::detail
