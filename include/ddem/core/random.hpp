#pragma once
// Deterministic random numbers for specimen generation (lattice randomisation, packings).
// <random> distributions are implementation-defined and are not used. next(), uniform() and
// symmetric() are fully specified integer arithmetic and exact conversions: the same stream on
// every machine, compiler and rank. normal() also calls std::log (and the correctly rounded
// std::sqrt): the same on every run and rank of one machine, possibly an ulp apart between libm
// versions.
#include <cmath>
#include <cstdint>

namespace ddem {

/// splitmix64 (Steele, Lea, Flood 2014; Vigna's reference splitmix64.c): the state starts at the
/// seed and every draw adds the golden-ratio increment, then mixes.
class SplitMix64 {
 public:
  explicit SplitMix64(std::uint64_t seed) : state_(seed) {}

  /// The stream of `seed` after `draws` calls of next(): the state advances by a fixed
  /// increment per draw, so any position of the stream is reached in O(1) (counter-based).
  static SplitMix64 at(std::uint64_t seed, std::uint64_t draws) {
    return SplitMix64(seed + draws * 0x9E3779B97F4A7C15ull);
  }

  std::uint64_t next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }

  /// Uniform in [0, 1): the top 53 bits times 2^-53 (exact).
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }

  /// Uniform in [-1, 1): 2 uniform() - 1 (exact).
  double symmetric() { return 2.0 * uniform() - 1.0; }

  /// Standard normal deviate by Marsaglia's polar method: pairs (u, v) = two symmetric() draws
  /// are rejected until 0 < s = u^2 + v^2 < 1, then u sqrt(-2 ln s / s) is returned and
  /// v sqrt(-2 ln s / s) is kept for the next call.
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u = 0, v = 0, s = 0;
    do {
      u = symmetric();
      v = symmetric();
      s = u * u + v * v;
    } while (!(s > 0 && s < 1));
    const double factor = std::sqrt(-2.0 * std::log(s) / s);
    spare_ = v * factor;
    has_spare_ = true;
    return u * factor;
  }

 private:
  std::uint64_t state_;
  double spare_ = 0;
  bool has_spare_ = false;
};

}  // namespace ddem
