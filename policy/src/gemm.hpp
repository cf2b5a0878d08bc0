// C += A * B for column-major float matrices, with the blocking buffers
// allocated once. Eigen's `C.noalias() += A * B` allocates its packing
// buffers on every call once they exceed EIGEN_STACK_ALLOCATION_LIMIT
// (128 KiB: a 400x300 layer with a 256 batch does), which would break the
// no-allocation-per-call rule of Policy. This calls the same Eigen kernel
// with a blocking object kept in the workspace. It uses Eigen 3.4's
// internal GEMM entry point; the Eigen version is pinned by Debian 12.
#pragma once

#include <Eigen/Core>

#include <memory>

namespace freefloat::policy::detail {

class PreallocatedGemm {
 public:
  // Sized for C (rows x max_cols) += A (rows x depth) * B (depth x max_cols).
  PreallocatedGemm(Eigen::Index rows, Eigen::Index max_cols, Eigen::Index depth);
  PreallocatedGemm(const PreallocatedGemm&) = delete;
  PreallocatedGemm& operator=(const PreallocatedGemm&) = delete;
  ~PreallocatedGemm();

  // c.cols() <= max_cols; shapes must agree (checked by the caller).
  void accumulate(const Eigen::MatrixXf& a, const Eigen::Ref<const Eigen::MatrixXf>& b,
                  Eigen::Ref<Eigen::MatrixXf> c);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace freefloat::policy::detail
