#pragma once
// Configuration messages shared by several processes -> library structs. Absent fields keep
// the library defaults, so a file names only what it changes.
#include <Eigen/Core>

#include "harrier/model/arena.hpp"
#include "harrier/model/ducted_fan.hpp"
#include "model_config.pb.h"

namespace harrier::config {

/// Library defaults overridden by the fields present in `config`.
model::DuctedFanParams FromConfig(const DuctedFan& config);
/// Library defaults overridden by the fields present; throws ConfigError ("field 'arena':
/// ...") when the extent it makes is empty.
model::Arena FromConfig(const Arena& config);

/// `repeated double` of a configuration, when present (size checked by the schema).
template <int N, typename Repeated>
Eigen::Matrix<double, N, 1> VectorOr(const Repeated& values, const Eigen::Matrix<double, N, 1>& fallback) {
  if (values.size() != N) return fallback;
  Eigen::Matrix<double, N, 1> v;
  for (int i = 0; i < N; ++i) v(i) = values.Get(i);
  return v;
}

}  // namespace harrier::config
