// Trainable multilayer perceptron: batched forward and backward passes.
//
// An Mlp describes the architecture only (layer sizes, activations). Its
// parameters live in a caller-owned flat array, so one Mlp serves an online
// network and its target copy, and Adam and soft updates are plain loops over
// flat arrays. Layout of that array, layer by layer: the weight (out x in,
// column-major) then the bias (out).
//
// Batches are column-major matrices with one sample per column
// (features x batch). All buffers a pass needs live in an MlpWorkspace made
// once for the largest batch, so passes never allocate. A pass can work on a
// column range [col0, col0 + ncols) of the batch: threads split the batch
// this way without sharing writes (see Ddpg).
//
// Typical use:
//   Mlp<float> net(32, {400, 300}, 6, Activation::kRelu, Activation::kTanh);
//   std::vector<float> p(net.param_count()), g(net.param_count());
//   net.init_lillicrap(p.data(), rng, 3e-3);
//   MlpWorkspace<float> ws = net.make_workspace(128);
//   ws.input().leftCols(128) = x;  net.forward(p.data(), ws, 0, 128);
//   ws.output_grad().leftCols(128) = dloss_dout;
//   net.backward(p.data(), ws, 0, 128, /*input_grad=*/false);
//   net.weight_gradients(ws, 128, g.data(), 0, 1);
//
// Instantiated for float (training) and double (gradient checks).
#pragma once

#include <freefloat/common/random.hpp>
#include <freefloat/policy/network.hpp>

#include <Eigen/Core>

#include <cstdint>
#include <vector>

namespace freefloat::learner {

using policy::Activation;

template <typename Scalar>
class MlpWorkspace {
 public:
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  // Network input (in x max_batch); write the batch here before forward().
  Matrix& input() { return act_.front(); }
  // Network output (out x max_batch) after forward().
  Matrix& output() { return act_.back(); }
  const Matrix& output() const { return act_.back(); }
  // dLoss/dOutput (out x max_batch); write it before backward().
  Matrix& output_grad() { return output_grad_; }
  // dLoss/dInput (in x max_batch) after backward(..., input_grad = true).
  Matrix& input_grad() { return input_grad_; }
  // Post-activation output of layer l (l = 0 is the first hidden layer).
  const Matrix& activation(int l) const { return act_[static_cast<std::size_t>(l) + 1]; }
  int max_batch() const { return static_cast<int>(output_grad_.cols()); }

 private:
  template <typename>
  friend class Mlp;
  std::vector<Matrix> act_;  // act_[0] input, act_[l + 1] output of layer l
  std::vector<Matrix> dz_;   // dLoss/d(pre-activation) of layer l
  Matrix output_grad_;
  Matrix input_grad_;
};

template <typename Scalar>
class Mlp {
 public:
  struct Layer {
    int in = 0;
    int out = 0;
    Activation activation = Activation::kIdentity;
    std::int64_t weight_offset = 0;  // into the flat parameter array
    std::int64_t bias_offset = 0;
  };

  // Hidden layers use `hidden_activation`, the last layer `output_activation`.
  // Throws std::invalid_argument for non-positive sizes.
  Mlp(int inputs, const std::vector<int>& hidden, int outputs, Activation hidden_activation,
      Activation output_activation);

  int inputs() const { return layers_.front().in; }
  int outputs() const { return layers_.back().out; }
  const std::vector<Layer>& layers() const { return layers_; }
  std::int64_t param_count() const { return param_count_; }

  // Lillicrap et al. (2016) initialisation: hidden layers' weights and biases
  // uniform in +-1/sqrt(fan_in), the last layer's in +-final_range.
  void init_lillicrap(Scalar* params, common::Rng& rng, double final_range = 3e-3) const;

  MlpWorkspace<Scalar> make_workspace(int max_batch) const;

  // Forward pass over columns [col0, col0 + ncols) of ws.input().
  void forward(const Scalar* params, MlpWorkspace<Scalar>& ws, int col0, int ncols) const;

  // Back-propagates ws.output_grad() over the same columns, after forward()
  // on them, into the per-layer deltas (and ws.input_grad() if asked).
  // Weight gradients are a separate step because they sum over the batch.
  void backward(const Scalar* params, MlpWorkspace<Scalar>& ws, int col0, int ncols,
                bool input_grad) const;

  // Writes (overwrites) the gradient of every parameter, summed over columns
  // [0, batch), after backward() covered them. Rows of each layer are split
  // into `parts` contiguous pieces and only piece `part` is written, so that
  // `parts` threads can share the work. Returns the sum of squares of the
  // gradient entries written (for gradient-norm clipping) when `sumsq` is
  // true, else 0 (saves a pass over the gradient).
  double weight_gradients(MlpWorkspace<Scalar>& ws, int batch, Scalar* grad, int part, int parts,
                          bool sumsq = true) const;

  // The network as policy::NetworkWeights (float), for snapshots and export.
  policy::NetworkWeights export_weights(const Scalar* params) const;

 private:
  std::vector<Layer> layers_;
  std::int64_t param_count_ = 0;
};

extern template class Mlp<float>;
extern template class Mlp<double>;

}  // namespace freefloat::learner
