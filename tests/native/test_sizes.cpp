// signed_size (sizes.hpp): a container size into Eigen's and NumPy's signed lengths.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <string>
#include <type_traits>

#include "halfjoint/errors.hpp"
#include "halfjoint/sizes.hpp"

using halfjoint::Error;
using halfjoint::signed_size;

TEST(SignedSize, KeepsEveryValueThatFitsAndRefusesTheRest) {
  static_assert(std::is_same_v<decltype(signed_size(0)), Eigen::Index>);
  constexpr std::ptrdiff_t max = std::numeric_limits<std::ptrdiff_t>::max();
  EXPECT_EQ(signed_size(0), 0);
  EXPECT_EQ(signed_size(90), 90);
  EXPECT_EQ(signed_size(static_cast<std::size_t>(max)), max);
  const std::size_t too_big = static_cast<std::size_t>(max) + 1;  // 2^63: would wrap to -2^63
  try {
    signed_size(too_big);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()),
              "size 9223372036854775808 does not fit a signed length (at "
              "most 9223372036854775807)");
  }
  EXPECT_THROW(signed_size(SIZE_MAX), Error);
}
