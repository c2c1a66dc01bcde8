#pragma once
// Second-order forward-mode automatic differentiation for the collocation comparator's
// exact Hessians: a value, its gradient and its (symmetric) Hessian with respect to N
// seeded variables. For a scalar function phi of the operand g:
//   d(phi(g))   = phi'(g) dg
//   d2(phi(g))  = phi'(g) d2g + phi''(g) dg dg'
// and for products d2(f g) = f d2g + g d2f + df dg' + dg df'.
// Ceres' Jet<Jet<double, N>, N> would do the same, but the model headers multiply by
// plain doubles, which nested Jets do not accept.
#include <Eigen/Core>
#include <cmath>
#include <limits>

namespace harrier::collocation::internal {

template <int N>
struct SecondOrderJet {
  using Gradient = Eigen::Matrix<double, N, 1>;
  using Hessian = Eigen::Matrix<double, N, N>;
  double a = 0.0;
  Gradient v = Gradient::Zero();
  Hessian h = Hessian::Zero();

  SecondOrderJet() = default;
  SecondOrderJet(double value) : a(value) {}  // NOLINT: constants mix with variables
  /// The variable number `index` with value `value`.
  SecondOrderJet(double value, int index) : a(value) { v(index) = 1.0; }

  SecondOrderJet& operator+=(const SecondOrderJet& g) { return *this = *this + g; }
  SecondOrderJet& operator-=(const SecondOrderJet& g) { return *this = *this - g; }
  SecondOrderJet& operator*=(const SecondOrderJet& g) { return *this = *this * g; }
  SecondOrderJet& operator/=(const SecondOrderJet& g) { return *this = *this / g; }

  friend SecondOrderJet operator+(const SecondOrderJet& f) { return f; }
  friend SecondOrderJet operator-(const SecondOrderJet& f) {
    SecondOrderJet r;
    r.a = -f.a;
    r.v = -f.v;
    r.h = -f.h;
    return r;
  }
  friend SecondOrderJet operator+(const SecondOrderJet& f, const SecondOrderJet& g) {
    SecondOrderJet r;
    r.a = f.a + g.a;
    r.v = f.v + g.v;
    r.h = f.h + g.h;
    return r;
  }
  friend SecondOrderJet operator-(const SecondOrderJet& f, const SecondOrderJet& g) {
    SecondOrderJet r;
    r.a = f.a - g.a;
    r.v = f.v - g.v;
    r.h = f.h - g.h;
    return r;
  }
  friend SecondOrderJet operator*(const SecondOrderJet& f, const SecondOrderJet& g) {
    SecondOrderJet r;
    r.a = f.a * g.a;
    r.v = f.a * g.v + g.a * f.v;
    r.h = f.a * g.h + g.a * f.h + f.v * g.v.transpose() + g.v * f.v.transpose();
    return r;
  }
  friend SecondOrderJet operator/(const SecondOrderJet& f, const SecondOrderJet& g) {
    const double inv = 1.0 / g.a;
    return f * Chain(g, inv, -inv * inv, 2.0 * inv * inv * inv);
  }
  // Scalar-only forms, cheaper than promoting the double.
  friend SecondOrderJet operator+(const SecondOrderJet& f, double s) { SecondOrderJet r = f; r.a += s; return r; }
  friend SecondOrderJet operator+(double s, const SecondOrderJet& f) { return f + s; }
  friend SecondOrderJet operator-(const SecondOrderJet& f, double s) { SecondOrderJet r = f; r.a -= s; return r; }
  friend SecondOrderJet operator-(double s, const SecondOrderJet& f) { return -f + s; }
  friend SecondOrderJet operator*(const SecondOrderJet& f, double s) {
    SecondOrderJet r;
    r.a = f.a * s;
    r.v = f.v * s;
    r.h = f.h * s;
    return r;
  }
  friend SecondOrderJet operator*(double s, const SecondOrderJet& f) { return f * s; }
  friend SecondOrderJet operator/(const SecondOrderJet& f, double s) { return f * (1.0 / s); }
  friend SecondOrderJet operator/(double s, const SecondOrderJet& g) {
    const double inv = 1.0 / g.a;
    return Chain(g, s * inv, -s * inv * inv, 2.0 * s * inv * inv * inv);
  }

  /// phi(g) from phi(g.a) = d0, phi'(g.a) = d1, phi''(g.a) = d2.
  static SecondOrderJet Chain(const SecondOrderJet& g, double d0, double d1, double d2) {
    SecondOrderJet r;
    r.a = d0;
    r.v = d1 * g.v;
    r.h = d1 * g.h + d2 * g.v * g.v.transpose();
    return r;
  }
  friend SecondOrderJet sin(const SecondOrderJet& g) {
    const double s = std::sin(g.a);
    return Chain(g, s, std::cos(g.a), -s);
  }
  friend SecondOrderJet cos(const SecondOrderJet& g) {
    const double c = std::cos(g.a);
    return Chain(g, c, -std::sin(g.a), -c);
  }
  friend SecondOrderJet sqrt(const SecondOrderJet& g) {
    const double s = std::sqrt(g.a);
    return Chain(g, s, 0.5 / s, -0.25 / (s * g.a));
  }
};

}  // namespace harrier::collocation::internal

namespace Eigen {
// Lets Eigen matrices hold SecondOrderJet (as ceres/jet.h does for Jet).
template <int N>
struct NumTraits<harrier::collocation::internal::SecondOrderJet<N>> {
  using Real = harrier::collocation::internal::SecondOrderJet<N>;
  using NonInteger = Real;
  using Nested = Real;
  using Literal = Real;
  enum {
    IsComplex = 0,
    IsInteger = 0,
    IsSigned = 1,
    RequireInitialization = 1,
    ReadCost = 1,
    AddCost = 1,
    MulCost = 3
  };
  static Real epsilon() { return Real(std::numeric_limits<double>::epsilon()); }
  static Real dummy_precision() { return Real(1e-12); }
  static Real highest() { return Real(std::numeric_limits<double>::max()); }
  static Real lowest() { return Real(-std::numeric_limits<double>::max()); }
  static int digits10() { return NumTraits<double>::digits10(); }
};
}  // namespace Eigen
