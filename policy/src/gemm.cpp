#include "gemm.hpp"

#include <Eigen/Core>

namespace freefloat::policy::detail {

using Blocking = Eigen::internal::gemm_blocking_space<Eigen::ColMajor, float, float, Eigen::Dynamic,
                                                      Eigen::Dynamic, Eigen::Dynamic>;
using Kernel = Eigen::internal::general_matrix_matrix_product<
    Eigen::Index, float, Eigen::ColMajor, false, float, Eigen::ColMajor, false, Eigen::ColMajor, 1>;

struct PreallocatedGemm::Impl {
  Impl(Eigen::Index rows, Eigen::Index cols, Eigen::Index depth)
      : blocking(rows, cols, depth, 1, true) {
    blocking.allocateAll();
  }
  Blocking blocking;
};

PreallocatedGemm::PreallocatedGemm(Eigen::Index rows, Eigen::Index max_cols, Eigen::Index depth)
    : impl_(std::make_unique<Impl>(rows, max_cols, depth)) {}

PreallocatedGemm::~PreallocatedGemm() = default;

void PreallocatedGemm::accumulate(const Eigen::MatrixXf& a,
                                  const Eigen::Ref<const Eigen::MatrixXf>& b,
                                  Eigen::Ref<Eigen::MatrixXf> c) {
  Kernel::run(c.rows(), c.cols(), a.cols(), a.data(), a.outerStride(), b.data(), b.outerStride(),
              c.data(), 1, c.outerStride(), 1.0f, impl_->blocking, nullptr);
}

}  // namespace freefloat::policy::detail
