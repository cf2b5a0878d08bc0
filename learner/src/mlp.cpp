#include "freefloat/learner/mlp.hpp"

#include "gemm.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace freefloat::learner {

template <typename Scalar>
Mlp<Scalar>::Mlp(int inputs, const std::vector<int>& hidden, int outputs,
                 Activation hidden_activation, Activation output_activation) {
  std::vector<int> sizes;
  sizes.push_back(inputs);
  sizes.insert(sizes.end(), hidden.begin(), hidden.end());
  sizes.push_back(outputs);
  for (std::size_t i = 0; i < sizes.size(); ++i) {
    if (sizes[i] <= 0) {
      throw std::invalid_argument("Mlp: layer size " + std::to_string(i) + " is " +
                                  std::to_string(sizes[i]) + "; every size must be >= 1");
    }
  }
  std::int64_t offset = 0;
  for (std::size_t i = 0; i + 1 < sizes.size(); ++i) {
    Layer l;
    l.in = sizes[i];
    l.out = sizes[i + 1];
    l.activation = (i + 2 == sizes.size()) ? output_activation : hidden_activation;
    l.weight_offset = offset;
    offset += static_cast<std::int64_t>(l.in) * l.out;
    l.bias_offset = offset;
    offset += l.out;
    layers_.push_back(l);
  }
  param_count_ = offset;
}

template <typename Scalar>
void Mlp<Scalar>::init_lillicrap(Scalar* params, common::Rng& rng, double final_range) const {
  for (std::size_t i = 0; i < layers_.size(); ++i) {
    const Layer& l = layers_[i];
    const double r = (i + 1 == layers_.size()) ? final_range : 1.0 / std::sqrt(double(l.in));
    const std::int64_t n = static_cast<std::int64_t>(l.in) * l.out + l.out;
    for (std::int64_t j = 0; j < n; ++j) {
      params[l.weight_offset + j] = static_cast<Scalar>(rng.uniform(-r, r));
    }
  }
}

template <typename Scalar>
MlpWorkspace<Scalar> Mlp<Scalar>::make_workspace(int max_batch) const {
  if (max_batch <= 0) throw std::invalid_argument("Mlp::make_workspace: max_batch must be >= 1");
  MlpWorkspace<Scalar> ws;
  ws.act_.emplace_back(inputs(), max_batch);
  ws.act_.back().setZero();
  for (const Layer& l : layers_) {
    ws.act_.emplace_back(l.out, max_batch);
    ws.act_.back().setZero();
    ws.dz_.emplace_back(l.out, max_batch);
    ws.dz_.back().setZero();
  }
  ws.output_grad_.setZero(outputs(), max_batch);
  ws.input_grad_.setZero(inputs(), max_batch);
  return ws;
}

template <typename Scalar>
void Mlp<Scalar>::forward(const Scalar* params, MlpWorkspace<Scalar>& ws, int col0,
                          int ncols) const {
  for (std::size_t i = 0; i < layers_.size(); ++i) {
    const Layer& l = layers_[i];
    const Scalar* x = ws.act_[i].data() + static_cast<std::int64_t>(col0) * l.in;
    Scalar* h = ws.act_[i + 1].data() + static_cast<std::int64_t>(col0) * l.out;
    detail::gemm(false, false, l.out, ncols, l.in, Scalar(1), params + l.weight_offset, l.out, x,
                 l.in, Scalar(0), h, l.out);
    // Bias and activation fused in one pass over the fresh (cache-hot) output.
    const Scalar* b = params + l.bias_offset;
    for (int c = 0; c < ncols; ++c) {
      Scalar* col = h + static_cast<std::int64_t>(c) * l.out;
      switch (l.activation) {
        case Activation::kRelu:
          for (int r = 0; r < l.out; ++r) col[r] = std::max(col[r] + b[r], Scalar(0));
          break;
        case Activation::kTanh:
          for (int r = 0; r < l.out; ++r) col[r] = std::tanh(col[r] + b[r]);
          break;
        case Activation::kIdentity:
          for (int r = 0; r < l.out; ++r) col[r] += b[r];
          break;
      }
    }
  }
}

template <typename Scalar>
void Mlp<Scalar>::backward(const Scalar* params, MlpWorkspace<Scalar>& ws, int col0, int ncols,
                           bool input_grad) const {
  for (std::size_t ii = layers_.size(); ii-- > 0;) {
    const Layer& l = layers_[ii];
    const std::int64_t off = static_cast<std::int64_t>(col0) * l.out;
    const Scalar* upstream = (ii + 1 == layers_.size())
                                 ? ws.output_grad_.data() + off
                                 : ws.dz_[ii].data() + off;  // holds dL/dh, made below
    const Scalar* h = ws.act_[ii + 1].data() + off;
    Scalar* dz = ws.dz_[ii].data() + off;
    const std::int64_t n = static_cast<std::int64_t>(ncols) * l.out;
    // dL/dz from dL/dh, using the post-activation values (relu: h > 0 iff z > 0).
    switch (l.activation) {
      case Activation::kRelu:
        for (std::int64_t j = 0; j < n; ++j) dz[j] = h[j] > Scalar(0) ? upstream[j] : Scalar(0);
        break;
      case Activation::kTanh:
        for (std::int64_t j = 0; j < n; ++j) dz[j] = upstream[j] * (Scalar(1) - h[j] * h[j]);
        break;
      case Activation::kIdentity:
        if (dz != upstream) std::copy(upstream, upstream + n, dz);
        break;
    }
    if (ii == 0 && !input_grad) break;
    // dL/dx = W^T dz, written where the previous layer's dz will be made in place.
    Scalar* dx = (ii == 0) ? ws.input_grad_.data() + static_cast<std::int64_t>(col0) * l.in
                           : ws.dz_[ii - 1].data() + static_cast<std::int64_t>(col0) * l.in;
    detail::gemm(true, false, l.in, ncols, l.out, Scalar(1), params + l.weight_offset, l.out, dz,
                 l.out, Scalar(0), dx, l.in);
  }
}

template <typename Scalar>
double Mlp<Scalar>::weight_gradients(MlpWorkspace<Scalar>& ws, int batch, Scalar* grad, int part,
                                     int parts, bool want_sumsq) const {
  double sumsq = 0.0;
  for (std::size_t i = 0; i < layers_.size(); ++i) {
    const Layer& l = layers_[i];
    const int r0 = static_cast<int>(static_cast<std::int64_t>(l.out) * part / parts);
    const int r1 = static_cast<int>(static_cast<std::int64_t>(l.out) * (part + 1) / parts);
    if (r1 <= r0) continue;
    const Scalar* dz = ws.dz_[i].data();
    Scalar* gw = grad + l.weight_offset;
    // dW[r0:r1, :] = dz[r0:r1, 0:batch] * x[:, 0:batch]^T
    detail::gemm(false, true, r1 - r0, l.in, batch, Scalar(1), dz + r0, l.out, ws.act_[i].data(),
                 l.in, Scalar(0), gw + r0, l.out);
    Scalar* gb = grad + l.bias_offset;
    for (int r = r0; r < r1; ++r) gb[r] = Scalar(0);
    for (int c = 0; c < batch; ++c) {
      const Scalar* col = dz + static_cast<std::int64_t>(c) * l.out;
      for (int r = r0; r < r1; ++r) gb[r] += col[r];
    }
    if (!want_sumsq) continue;
    for (int c = 0; c < l.in; ++c) {
      const Scalar* col = gw + static_cast<std::int64_t>(c) * l.out;
      for (int r = r0; r < r1; ++r) sumsq += double(col[r]) * double(col[r]);
    }
    for (int r = r0; r < r1; ++r) sumsq += double(gb[r]) * double(gb[r]);
  }
  return sumsq;
}

template <typename Scalar>
policy::NetworkWeights Mlp<Scalar>::export_weights(const Scalar* params) const {
  policy::NetworkWeights w;
  for (const Layer& l : layers_) {
    policy::DenseLayer d;
    d.weight = Eigen::Map<const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>>(
                   params + l.weight_offset, l.out, l.in)
                   .template cast<float>();
    d.bias =
        Eigen::Map<const Eigen::Matrix<Scalar, Eigen::Dynamic, 1>>(params + l.bias_offset, l.out)
            .template cast<float>();
    d.activation = l.activation;
    w.layers.push_back(std::move(d));
  }
  return w;
}

template class Mlp<float>;
template class Mlp<double>;

}  // namespace freefloat::learner
