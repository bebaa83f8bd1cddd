// Private random-number helpers of rbm.cc and metric.cc. The standard distributions
// (std::uniform_real_distribution, std::normal_distribution, std::shuffle) are implementation-
// defined, so the same seed could give different models with another standard library; these are
// defined here in terms of std::mt19937_64's output, which the standard pins down bit for bit.
#ifndef MOTIONDB_SRC_LEARNING_RANDOM_H_
#define MOTIONDB_SRC_LEARNING_RANDOM_H_

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <random>
#include <utility>
#include <vector>

namespace motiondb::learning_random {

// std::mt19937_64's exact sequence for the same seed (the standard pins it down: its 10000th
// draw is 9981545732273789042), generated 312 words at a time: the state update and the
// tempering run as branch-free loops over the whole block, so one draw is a load and an
// increment instead of libstdc++'s per-call branch and tempering (Rbm::train draws one word
// per two hidden states: 3.75 M an epoch of 10,000 rows; doc/performance.md, section 4).
class Mt19937_64Blocks {
 public:
  using result_type = std::uint64_t;
  static constexpr int kWords = 312;

  explicit Mt19937_64Blocks(std::uint64_t seed) {
    state_[0] = seed;
    for (int i = 1; i < kWords; ++i) {
      const std::uint64_t previous = state_[i - 1];
      state_[i] =
          6364136223846793005ULL * (previous ^ (previous >> 62)) + static_cast<std::uint64_t>(i);
    }
  }
  static constexpr result_type min() { return 0; }
  static constexpr result_type max() { return ~result_type{0}; }

  result_type operator()() {
    if (next_ == kWords) refill();
    return out_[next_++];
  }

  // The next draws as n 32-bit words, as draw_words32 below makes them, copied a block at a time.
  void words32(std::uint32_t* out, std::size_t n) {
    std::size_t i = 0;
    while (n - i >= 2) {
      if (next_ == kWords) refill();
      const std::size_t pairs = std::min((n - i) / 2, static_cast<std::size_t>(kWords - next_));
      const std::uint64_t* draws = out_ + next_;
      std::uint32_t* words = out + i;
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
      std::memcpy(words, draws, pairs * sizeof(std::uint64_t));  // low half first in memory
#else
      for (std::size_t k = 0; k < pairs; ++k) {
        words[2 * k] = static_cast<std::uint32_t>(draws[k]);
        words[2 * k + 1] = static_cast<std::uint32_t>(draws[k] >> 32);
      }
#endif
      next_ += static_cast<int>(pairs);
      i += 2 * pairs;
    }
    if (i < n) out[i] = static_cast<std::uint32_t>((*this)());
  }

 private:
  static constexpr int kShift = 156;  // m
  static constexpr std::uint64_t kMatrix = 0xB5026F5AA96619E9ULL;
  static constexpr std::uint64_t kUpper = ~std::uint64_t{0} << 31;
  static constexpr std::uint64_t kLower = ~kUpper;

  static std::uint64_t twist(std::uint64_t x, std::uint64_t y, std::uint64_t z) {
    const std::uint64_t joined = (x & kUpper) | (y & kLower);
    return z ^ (joined >> 1) ^ ((0 - (joined & 1)) & kMatrix);
  }

  void refill() {
    int k = 0;
    for (; k < kWords - kShift; ++k) {
      state_[k] = twist(state_[k], state_[k + 1], state_[k + kShift]);
    }
    // An even trip count (154), so that GCC's -O2 vectorizes the loop; then the 155th word.
    for (; k < kWords - 2; ++k) {
      state_[k] = twist(state_[k], state_[k + 1], state_[k + kShift - kWords]);
    }
    state_[k] = twist(state_[k], state_[k + 1], state_[k + kShift - kWords]);
    state_[kWords - 1] = twist(state_[kWords - 1], state_[0], state_[kShift - 1]);
    for (int i = 0; i < kWords; ++i) {
      std::uint64_t z = state_[i];
      z ^= (z >> 29) & 0x5555555555555555ULL;
      z ^= (z << 17) & 0x71D67FFFEDA60000ULL;
      z ^= (z << 37) & 0xFFF7EEE000000000ULL;
      z ^= z >> 43;
      out_[i] = z;
    }
    next_ = 0;
  }

  std::uint64_t state_[kWords];
  std::uint64_t out_[kWords];
  int next_ = kWords;
};

// The helpers below take std::mt19937_64 or Mt19937_64Blocks (the same draws for the same seed).

// Uniform in [0, 1): the top 53 bits of one draw.
template <class Rng>
double uniform01(Rng& rng) {
  return static_cast<double>(rng() >> 11) * (1.0 / 9007199254740992.0);
}

// Uniform integer in [0, bound), bound >= 1, without modulo bias: draws below 2^64 mod bound are
// rejected (at most one draw in two is, so the loop ends quickly).
template <class Rng>
std::uint64_t uniform_below(Rng& rng, std::uint64_t bound) {
  const std::uint64_t reject_below = (0 - bound) % bound;
  for (;;) {
    const std::uint64_t x = rng();
    if (x >= reject_below) return x % bound;
  }
}

// n 32-bit words, two from each draw: the low half first, then the high half (an odd n leaves
// the last draw's high half unused). Explicit shifts, so the words do not depend on byte order.
template <class Rng>
void draw_words32(Rng& rng, std::uint32_t* out, std::size_t n) {
  std::size_t i = 0;
  for (; i + 1 < n; i += 2) {
    const std::uint64_t x = rng();
    out[i] = static_cast<std::uint32_t>(x);
    out[i + 1] = static_cast<std::uint32_t>(x >> 32);
  }
  if (i < n) out[i] = static_cast<std::uint32_t>(rng());
}
inline void draw_words32(Mt19937_64Blocks& rng, std::uint32_t* out, std::size_t n) {
  rng.words32(out, n);
}

// Standard normal by Box-Muller, one value per two uniform draws.
template <class Rng>
double standard_normal(Rng& rng) {
  const double u1 = 1.0 - uniform01(rng);  // (0, 1]: log is finite
  const double u2 = uniform01(rng);
  constexpr double kTwoPi = 6.283185307179586476925286766559;
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(kTwoPi * u2);
}

// Fisher-Yates shuffle.
template <class T, class Rng>
void shuffle(std::vector<T>& items, Rng& rng) {
  for (std::size_t i = items.size(); i > 1; --i) {
    const std::size_t j = static_cast<std::size_t>(uniform_below(rng, i));
    std::swap(items[i - 1], items[j]);
  }
}

}  // namespace motiondb::learning_random

#endif  // MOTIONDB_SRC_LEARNING_RANDOM_H_
