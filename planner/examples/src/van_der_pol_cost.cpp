#include "van_der_pol_cost.hpp"

#include "harrier/examples/van_der_pol.hpp"

namespace harrier::examples {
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

std::unique_ptr<ntg::PointFunction> MakeVanDerPolStageCost() {
  return ntg::MakeAutoDiffPointFunction<3, kVanDerPolFlatDim>(VanDerPolStageCost{});
}

}  // namespace harrier::examples
