#include "van_der_pol_cost.hpp"

#include "harrier/planner/van_der_pol.hpp"

namespace harrier::planner {
namespace {

// Residual layout: r = (x1, x2, u).
struct VanDerPolStageCost {
  template <typename T>
  bool operator()(const T* z, const T& /*horizon*/, T* r) const {
    VanDerPolFromFlat(z, r, r + 2);
    return true;
  }
};

}  // namespace

std::unique_ptr<PointFunction> MakeVanDerPolStageCost() {
  return MakeAutoDiffPointFunction<3, kVanDerPolFlatDim>(VanDerPolStageCost{});
}

}  // namespace harrier::planner
