// DDPG's update (rgsc/agents/ddpg.py, DDPG.reference_update) with its backward passes
// written out, bit-identical to autograd's. Each step calls the kernel autograd's derivative
// formula calls, on operands of the same layout: for y = x W^T + b (addmm) the input
// gradient is mm(g, W), the weight gradient mm(g^T, x) and the bias gradient sum(g, 0);
// ReLU's is threshold_backward(g, y, 0) and tanh's tanh_backward(g, y). The losses'
// gradients are formed in autograd's order: mean divides a tensor of ones by the batch size
// (the seeds `mean`, `neg_mean`); square gives g * (2 td); w * td^2 gives (g * w) * (2 td).
// No tensor receives two gradient contributions, so there is no accumulation order to
// match. A batch of one is left to autograd, which picks other kernels for one row.
#include <ATen/ATen.h>
#include <c10/core/InferenceMode.h>
#include <torch/csrc/utils/pybind.h>

#include <vector>

using at::Tensor;
using TL = std::vector<Tensor>;

namespace {

// Actor tensors: [w_1, b_1, ..., w_k, b_k, w_out, b_out, offset, scale].
Tensor actor_forward(const TL& net, const Tensor& obs, TL* saved) {
  const size_t nh = (net.size() - 4) / 2;
  Tensor x = obs;
  for (size_t i = 0; i < nh; ++i) {
    x = at::relu(at::linear(x, net[2 * i], net[2 * i + 1]));
    if (saved) saved->push_back(x);
  }
  Tensor y = at::tanh(at::linear(x, net[2 * nh], net[2 * nh + 1]));
  if (saved) saved->push_back(y);
  return at::addcmul(net[2 * nh + 2], net[2 * nh + 3], y);
}

// Critic tensors: [w_obs, b_obs, w_jh, b_jh, w_ja, w_2, b_2, ..., w_out, b_out].
Tensor critic_forward(const TL& net, const Tensor& obs, const Tensor& action, TL* saved) {
  Tensor h = at::relu(at::linear(obs, net[0], net[1]));
  saved->push_back(h);
  Tensor x = at::relu(at::addmm(at::linear(h, net[2], net[3]), action, net[4].t()));
  saved->push_back(x);
  const size_t nh = (net.size() - 7) / 2;
  for (size_t i = 0; i < nh; ++i) {
    x = at::relu(at::linear(x, net[5 + 2 * i], net[6 + 2 * i]));
    saved->push_back(x);
  }
  return at::linear(x, net[net.size() - 2], net[net.size() - 1]);
}

// Backward from dL/dQ to the joint layer's pre-activation; with `upper`, the weight and
// bias gradients of the layers above it, bottom to top (weight, bias per layer).
Tensor critic_top_back(const TL& net, const TL& saved, Tensor g, TL* upper) {
  TL top;  // weights above the joint layer, bottom to top
  const size_t nh = (net.size() - 7) / 2;
  for (size_t i = 0; i < nh; ++i) top.push_back(net[5 + 2 * i]);
  top.push_back(net[net.size() - 2]);
  TL rev;
  for (size_t k = top.size(); k-- > 0;) {
    const Tensor& x = saved[k + 1];
    Tensor gx = at::mm(g, top[k]);
    if (upper) {
      rev.push_back(at::sum(g, {0}));
      rev.push_back(at::mm(g.t(), x));
    }
    g = at::threshold_backward(gx, x, 0);
  }
  if (upper) upper->assign(rev.rbegin(), rev.rend());
  return g;
}

TL critic_grads(const TL& net, const Tensor& obs, const Tensor& action, const TL& saved,
                const Tensor& g_q) {
  TL upper;
  Tensor g = critic_top_back(net, saved, g_q, &upper);
  const Tensor& h = saved[0];
  Tensor g_h = at::mm(g, net[2]);
  Tensor g_wh = at::mm(g.t(), h);
  Tensor g_bj = at::sum(g, {0});
  Tensor g_wa = at::mm(g.t(), action);
  g = at::threshold_backward(g_h, h, 0);
  TL out{at::mm(g.t(), obs), at::sum(g, {0}), g_wh, g_bj, g_wa};
  out.insert(out.end(), upper.begin(), upper.end());
  return out;
}

TL actor_grads(const TL& net, const Tensor& obs, const TL& saved, const Tensor& g_action) {
  const size_t nh = (net.size() - 4) / 2;
  Tensor g = at::tanh_backward(g_action * net[2 * nh + 3], saved.back());
  TL rev;
  for (size_t k = nh + 1; k-- > 0;) {
    const Tensor& x = k == 0 ? obs : saved[k - 1];
    rev.push_back(at::sum(g, {0}));
    rev.push_back(at::mm(g.t(), x));
    if (k > 0) g = at::threshold_backward(at::mm(g, net[2 * k]), x, 0);
  }
  return TL(rev.rbegin(), rev.rend());
}

struct Adam {
  TL params, m, v, steps;
  Tensor shared;
  double lr, weight_decay;
  void step(const TL& grads) {
    shared.add_(1);
    at::_fused_adam_(params, grads, m, v, {}, steps, lr, 0.9, 0.999, weight_decay, 1e-8,
                     false, false, std::nullopt, std::nullopt);
  }
};

class Learner {
 public:
  Learner(TL actor, TL critic, TL actor_t, TL critic_t, TL online, TL target,
          TL a_params, TL a_m, TL a_v, Tensor a_step, double a_lr, double a_wd,
          TL c_params, TL c_m, TL c_v, Tensor c_step, double c_lr, double c_wd,
          Tensor mean, Tensor neg_mean, double gamma, double tau)
      : actor_(std::move(actor)), critic_(std::move(critic)), actor_t_(std::move(actor_t)),
        critic_t_(std::move(critic_t)), online_(std::move(online)), target_(std::move(target)),
        mean_(std::move(mean)), neg_mean_(std::move(neg_mean)), gamma_(gamma), tau_(tau) {
    actor_opt_ = {a_params, a_m, a_v, TL(a_params.size(), a_step), a_step, a_lr, a_wd};
    critic_opt_ = {c_params, c_m, c_v, TL(c_params.size(), c_step), c_step, c_lr, c_wd};
  }

  // The training loop's acting forward, actor(obs) for one row, as actor_forward makes it.
  Tensor act(const Tensor& obs) {
    c10::InferenceMode guard;
    return actor_forward(actor_, obs, nullptr);
  }

  Tensor learn(const Tensor& obs, const Tensor& actions, const Tensor& rewards,
               const Tensor& next_obs, const Tensor& dones, const c10::optional<Tensor>& w) {
    c10::InferenceMode guard;
    Tensor mu_next = actor_forward(actor_t_, next_obs, nullptr);
    TL scratch;
    Tensor q_next = critic_forward(critic_t_, next_obs, mu_next, &scratch);
    Tensor y = at::addcmul(rewards, at::rsub(dones, 1.0), q_next, gamma_);
    TL saved;
    Tensor q = critic_forward(critic_, obs, actions, &saved);
    Tensor td = at::sub(y, q);
    Tensor g = w.has_value() ? at::mul(mean_, *w) : mean_;
    Tensor g_q = at::neg(at::mul(g, at::mul(td, 2.0)));
    critic_opt_.step(critic_grads(critic_, obs, actions, saved, g_q));

    TL saved_a, saved_c;
    Tensor mu = actor_forward(actor_, obs, &saved_a);
    critic_forward(critic_, obs, mu, &saved_c);
    Tensor g_mu = at::mm(critic_top_back(critic_, saved_c, neg_mean_, nullptr), critic_[4]);
    actor_opt_.step(actor_grads(actor_, obs, saved_a, g_mu));

    at::_foreach_lerp_(target_, online_, tau_);
    return td;
  }

 private:
  TL actor_, critic_, actor_t_, critic_t_, online_, target_;
  Tensor mean_, neg_mean_;
  double gamma_, tau_;
  Adam actor_opt_, critic_opt_;
};

}  // namespace

PYBIND11_MODULE(TORCH_EXTENSION_NAME, m) {
  pybind11::class_<Learner>(m, "Learner")
      .def(pybind11::init<TL, TL, TL, TL, TL, TL, TL, TL, TL, Tensor, double, double, TL, TL,
                          TL, Tensor, double, double, Tensor, Tensor, double, double>())
      .def("act", &Learner::act)
      .def("learn", &Learner::learn, pybind11::call_guard<pybind11::gil_scoped_release>());
}
