// Private random-number helpers of rbm.cc and metric.cc. The standard distributions
// (std::uniform_real_distribution, std::normal_distribution, std::shuffle) are implementation-
// defined, so the same seed could give different models with another standard library; these are
// defined here in terms of std::mt19937_64's output, which the standard pins down bit for bit.
#ifndef MOTIONDB_SRC_LEARNING_RANDOM_H_
#define MOTIONDB_SRC_LEARNING_RANDOM_H_

#include <cmath>
#include <cstdint>
#include <random>
#include <utility>
#include <vector>

namespace motiondb::learning_random {

// Uniform in [0, 1): the top 53 bits of one draw.
inline double uniform01(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * (1.0 / 9007199254740992.0);
}

// Uniform integer in [0, bound), bound >= 1, without modulo bias: draws below 2^64 mod bound are
// rejected (at most one draw in two is, so the loop ends quickly).
inline std::uint64_t uniform_below(std::mt19937_64& rng, std::uint64_t bound) {
  const std::uint64_t reject_below = (0 - bound) % bound;
  for (;;) {
    const std::uint64_t x = rng();
    if (x >= reject_below) return x % bound;
  }
}

// Standard normal by Box-Muller, one value per two uniform draws.
inline double standard_normal(std::mt19937_64& rng) {
  const double u1 = 1.0 - uniform01(rng);  // (0, 1]: log is finite
  const double u2 = uniform01(rng);
  constexpr double kTwoPi = 6.283185307179586476925286766559;
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(kTwoPi * u2);
}

// Fisher-Yates shuffle.
template <class T>
void shuffle(std::vector<T>& items, std::mt19937_64& rng) {
  for (std::size_t i = items.size(); i > 1; --i) {
    const std::size_t j = static_cast<std::size_t>(uniform_below(rng, i));
    std::swap(items[i - 1], items[j]);
  }
}

}  // namespace motiondb::learning_random

#endif  // MOTIONDB_SRC_LEARNING_RANDOM_H_
