#pragma once
// Angles: pi, and the wrap every angle error is taken through.
#include <cmath>

namespace harrier::model {

constexpr double kPi = 3.14159265358979323846;

/// a wrapped to (-pi, pi] [rad].
inline double WrapAngle(double a) {
  a = std::remainder(a, 2.0 * kPi);
  return a <= -kPi ? a + 2.0 * kPi : a;
}

}  // namespace harrier::model
