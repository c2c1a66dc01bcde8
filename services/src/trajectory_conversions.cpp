#include "harrier/services/trajectory_conversions.hpp"

#include <cmath>

namespace harrier::services {
namespace {
constexpr std::size_t kMaxKnots = 64;          // idl/trajectory.idl bounds
constexpr std::size_t kMaxCoefficients = 192;
}  // namespace

bool ToMsg(const model::SplineTrajectory& t, msg::Trajectory* out, std::string* error) {
  if (t.outputs.empty()) {
    *error = "trajectory has no outputs";
    return false;
  }
  const model::SplineOutput& first = t.outputs.front();
  std::size_t total = 0;
  for (const model::SplineOutput& o : t.outputs) {
    if (o.order != first.order || o.knots_s != first.knots_s ||
        o.coefficients.size() != first.coefficients.size()) {
      *error = "outputs differ in order, knots or size: one knot vector per message";
      return false;
    }
    total += static_cast<std::size_t>(o.coefficients.size());
  }
  if (first.knots_s.size() > kMaxKnots || total > kMaxCoefficients) {
    *error = "spline too large for idl/trajectory.idl (" + std::to_string(first.knots_s.size()) +
             " knots, " + std::to_string(total) + " coefficients)";
    return false;
  }
  out->horizon_s(t.horizon_s);
  out->order(static_cast<uint32_t>(first.order));
  out->num_outputs(static_cast<uint32_t>(t.outputs.size()));
  out->knots() = first.knots_s;
  out->coefficients().clear();
  for (const model::SplineOutput& o : t.outputs) {
    out->coefficients().insert(out->coefficients().end(), o.coefficients.data(),
                               o.coefficients.data() + o.coefficients.size());
  }
  return true;
}

bool FromMsg(const msg::Trajectory& in, model::SplineTrajectory* out, std::string* error) {
  const std::size_t outputs = in.num_outputs();
  const std::size_t order = in.order();
  const std::size_t knots = in.knots().size();
  if (outputs == 0 || order < 1 || in.coefficients().size() % outputs != 0) {
    *error = "inconsistent sizes: " + std::to_string(outputs) + " outputs, " +
             std::to_string(in.coefficients().size()) + " coefficients, order " +
             std::to_string(order);
    return false;
  }
  const std::size_t per_output = in.coefficients().size() / outputs;
  if (knots != per_output + order) {
    *error = "knot vector has " + std::to_string(knots) + " knots, expected coefficients + order = " +
             std::to_string(per_output + order);
    return false;
  }
  if (!std::isfinite(in.horizon_s()) || in.horizon_s() <= 0.0) {
    *error = "horizon " + std::to_string(in.horizon_s()) + " s is not positive";
    return false;
  }
  for (std::size_t i = 0; i < knots; ++i) {
    if (!std::isfinite(in.knots()[i]) || (i > 0 && in.knots()[i] < in.knots()[i - 1])) {
      *error = "knot " + std::to_string(i) + " is not finite or decreases";
      return false;
    }
  }
  for (double c : in.coefficients()) {
    if (!std::isfinite(c)) {
      *error = "a coefficient is not finite";
      return false;
    }
  }
  out->horizon_s = in.horizon_s();
  out->outputs.assign(outputs, model::SplineOutput{});
  for (std::size_t j = 0; j < outputs; ++j) {
    model::SplineOutput& o = out->outputs[j];
    o.order = static_cast<int>(order);
    o.knots_s = in.knots();
    o.coefficients =
        Eigen::Map<const Eigen::VectorXd>(in.coefficients().data() + j * per_output,
                                          static_cast<Eigen::Index>(per_output));
  }
  return true;
}

}  // namespace harrier::services
