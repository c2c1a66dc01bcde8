#pragma once
#include "harrier/model/types.hpp"

namespace harrier::model {

/// One classical Runge-Kutta 4 step of dq/dt = f(q, u) with u held over [t, t + dt].
template <typename Model>
StateVector Rk4Step(const Model& model, const StateVector& q, const InputVector& u, double dt_s) {
  const StateVector k1 = model.Derivative(q, u);
  const StateVector k2 = model.Derivative(q + 0.5 * dt_s * k1, u);
  const StateVector k3 = model.Derivative(q + 0.5 * dt_s * k2, u);
  const StateVector k4 = model.Derivative(q + dt_s * k3, u);
  return q + (dt_s / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

}  // namespace harrier::model
