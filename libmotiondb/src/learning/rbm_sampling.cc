#include "rbm_sampling.h"

namespace motiondb::rbm_sampling {
namespace {

template <class S>
void states_below(const S* probability, const std::uint32_t* u, S* state, std::size_t n) {
  const S scale = S(16777216);  // 2^24
  for (std::size_t i = 0; i < n; ++i) {
    const S uniform = static_cast<S>(static_cast<std::int32_t>(u[i] >> 8));
    state[i] = uniform < probability[i] * scale ? S(1) : S(0);
  }
}

}  // namespace

void bernoulli_states(const float* probability, const std::uint32_t* u, float* state,
                      std::size_t n) {
  states_below(probability, u, state, n);
}

void bernoulli_states(const double* probability, const std::uint32_t* u, double* state,
                      std::size_t n) {
  states_below(probability, u, state, n);
}

}  // namespace motiondb::rbm_sampling
