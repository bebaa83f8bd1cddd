// Private to rbm.cc: the Bernoulli sampling pass of CD training, in its own translation unit so
// that it can be compiled for vectorization (libmotiondb/CMakeLists.txt).
#ifndef MOTIONDB_SRC_RBM_SAMPLING_H_
#define MOTIONDB_SRC_RBM_SAMPLING_H_

#include <cstddef>
#include <cstdint>

namespace motiondb::rbm_sampling {

// state[i] = 1 where u[i] >> 8, a uniform on the 2^24 multiples of 2^-24 in [0, 1) once scaled by
// 2^-24, is below probability[i], else 0; for i in [0, n). The arrays must not overlap.
void bernoulli_states(const float* probability, const std::uint32_t* u, float* state,
                      std::size_t n);
void bernoulli_states(const double* probability, const std::uint32_t* u, double* state,
                      std::size_t n);

}  // namespace motiondb::rbm_sampling

#endif  // MOTIONDB_SRC_RBM_SAMPLING_H_
