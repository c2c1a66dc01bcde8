// The structure the solver learns from the problem's functions (FindNonlinearEntries), the
// check of NonlinearFlatMask() hints against it, and the Levenberg-Marquardt path of
// problems without constraint rows.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "../src/evaluator.hpp"
#include "harrier/examples/min_time.hpp"
#include "harrier/examples/pvtol_flat.hpp"
#include "harrier/ntg/solver.hpp"
#include "harrier/planner/hover_mpc.hpp"

namespace harrier::ntg {
namespace {

// (z0 z1, sin(z2), 3 z3 + z4): nonlinear in z0, z1 (the product needs both), z2.
struct MixedFunction {
  template <typename T>
  bool operator()(const T* z, const T& /*horizon*/, T* r) const {
    using std::sin;
    r[0] = z[0] * z[1];
    r[1] = sin(z[2]);
    r[2] = 3.0 * z[3] + z[4];
    return true;
  }
};

TEST(StructureTest, FindsTheEntriesAFunctionIsNonlinearIn) {
  // Given a function with a product, a sine and an affine row, and no hint
  const auto f = MakeAutoDiffPointFunction<3, 5>(MixedFunction{});
  // When its structure is probed
  std::vector<char> nonlinear;
  ASSERT_TRUE(FindNonlinearEntries(*f, 1.0, Eigen::VectorXd::Zero(5), &nonlinear));
  // Then exactly the product's and the sine's entries are nonlinear
  EXPECT_EQ(nonlinear, (std::vector<char>{1, 1, 1, 0, 0}));
}

// A function that cannot be evaluated anywhere (a numerical failure).
struct Failing {
  template <typename T>
  bool operator()(const T* /*z*/, const T& /*horizon*/, T* /*r*/) const {
    return false;
  }
};

TEST(StructureTest, AFunctionThatFailsEverywhereIsTakenAsNonlinearInEveryEntry) {
  // Given a function that fails at every point
  const auto f = MakeAutoDiffPointFunction<1, 2>(Failing{});
  std::vector<char> nonlinear;
  // When no probe can evaluate it, then every entry is assumed nonlinear (safe)
  EXPECT_FALSE(FindNonlinearEntries(*f, 1.0, Eigen::Vector2d(3.0, 0.0), &nonlinear));
  EXPECT_EQ(nonlinear, (std::vector<char>{1, 1}));
}

OcpProblem MixedProblem(uint64_t hint) {
  OcpProblem p;
  p.outputs = {{model::BSplineSpec{5, 2, 3}, 4}};
  p.num_breakpoints = 6;
  p.integrated_cost = MakeAutoDiffPointFunction<3, 5>(MixedFunction{}, hint);
  return p;
}

TEST(StructureTest, AHintThatDeclaresANonlinearEntryAffineIsRefusedByName) {
  // Given a correct hint, and one that clears the sine's entry 2
  EXPECT_NO_THROW(NtgSolver(MixedProblem(0b00111)));
  try {
    // When a solver is built with the wrong one
    NtgSolver solver(MixedProblem(0b00011));
    FAIL() << "a wrong hint was trusted";
  } catch (const std::invalid_argument& e) {
    // Then it is refused, naming the function and the entry
    const std::string what = e.what();
    EXPECT_NE(what.find("integrated_cost"), std::string::npos) << what;
    EXPECT_NE(what.find("flat entry 2"), std::string::npos) << what;
  }
}

// Found == declared, entry by entry, for every function of p that declares a hint.
void ExpectHintsAgreeWithTheStructureFound(OcpProblem p) {
  const NtgEvaluator e(std::move(p));
  for (const auto& fs : e.structure()) {
    ASSERT_TRUE(fs.probed) << fs.name;
    const uint64_t hint = fs.function->NonlinearFlatMask();
    if (hint == ~uint64_t{0}) continue;  // no claim
    for (int k = 0; k < fs.function->NumFlat(); ++k) {
      EXPECT_EQ(fs.nonlinear[k] != 0, ((hint >> k) & 1u) != 0) << fs.name << " entry " << k;
    }
  }
}

TEST(StructureTest, TheBuiltInHintsAreExactlyTheStructureFound) {
  // Given the built-in formulations with their hand-written hints (hover MPC with its
  // environment rows, minimum time, PVTOL regulation), then each hint is what the probes
  // find: the hints add nothing the solver does not learn itself
  planner::HoverMpcConfig cfg;
  cfg.max_z_excursion_m = 1.0;
  cfg.z_floor_m = 0.8;
  cfg.circles = {{-3.0, 0.1, 0.3}};
  cfg.boxes = {{-2.0, -1.5, -0.4, 0.2}};
  const planner::HoverClf clf = planner::ComputeHoverClf(cfg.params, cfg.q_diag, cfg.r_diag, cfg.clf_gamma);
  ASSERT_TRUE(clf.ok) << clf.message;
  const auto target = std::make_shared<planner::HoverTarget>(planner::HoverTarget{0.5, -0.1});
  ExpectHintsAgreeWithTheStructureFound(planner::MakeHoverMpcProblem(cfg, clf, target));
  ExpectHintsAgreeWithTheStructureFound(examples::MakeMinTimeProblem(examples::MinTimeConfig{}));
  ExpectHintsAgreeWithTheStructureFound(examples::MakePvtolRegulation(examples::PvtolRegulationConfig{}));
}

TEST(StructureTest, AProblemWithoutHintsGetsTheFlatMapsStructure) {
  // Given the PVTOL point-to-point problem, written without any hint
  const NtgEvaluator e(examples::MakePvtolPointToPoint(examples::PvtolPointToPointConfig{}));
  // Then its cost and its input rows are found nonlinear in z1'', z1''', z1'''' and
  // z2'', .., z2'''' (theta and its derivatives, eq. 5), and in nothing else
  const std::vector<char> expected{0, 0, 1, 1, 1, 0, 0, 1, 1, 1};
  ASSERT_EQ(e.structure().size(), 2u);
  for (const auto& fs : e.structure()) EXPECT_EQ(fs.nonlinear, expected) << fs.name;
}

TEST(LeastSquaresTest, AProblemWithoutConstraintsReachesTheAugmentedLagrangiansOptimum) {
  // Given the unconstrained PVTOL regulation, solved by the default back end and by the
  // AL back end (TinySolver to its tight inner tolerances)
  examples::PvtolRegulationConfig cfg;
  cfg.declare_structure = false;
  NtgSolver sqp(examples::MakePvtolRegulation(cfg));
  NtgOptions al_options;
  al_options.backend = NtgBackend::kTinySolver;
  NtgSolver al(examples::MakePvtolRegulation(cfg), al_options);
  ASSERT_TRUE(sqp.SetGuess(examples::PvtolRegulationGuess(cfg)));
  ASSERT_TRUE(al.SetGuess(examples::PvtolRegulationGuess(cfg)));
  // When both solve cold
  const NtgResult r = sqp.Solve();
  const NtgResult reference = al.Solve();
  // Then both converge to the same cost and plan
  ASSERT_TRUE(r.ok()) << r.message;
  ASSERT_TRUE(reference.ok()) << reference.message;
  EXPECT_NEAR(r.cost, reference.cost, 1e-7 * reference.cost);
  EXPECT_LT((sqp.variables() - al.variables()).lpNorm<Eigen::Infinity>(), 1e-4);
  // And from that optimum, with the start moved 1 cm, the warm solve needs fewer iterations
  ASSERT_TRUE(sqp.SetInitialValues(0, examples::PvtolHoverInitialValues(cfg, cfg.x0_m + 0.01, cfg.y0_m)[0]));
  const NtgResult warm = sqp.Solve();
  ASSERT_TRUE(warm.ok()) << warm.message;
  EXPECT_LT(warm.outer_iterations, r.outer_iterations);
  EXPECT_LE(warm.outer_iterations, 6);
  EXPECT_NE(warm.cost, r.cost);
}

TEST(LeastSquaresTest, ItsTimeBudgetIsKept) {
  // Given the unconstrained PVTOL regulation and a budget that ends before the first
  // iteration
  examples::PvtolRegulationConfig cfg;
  NtgSolver solver(examples::MakePvtolRegulation(cfg));
  ASSERT_TRUE(solver.SetGuess(examples::PvtolRegulationGuess(cfg)));
  // When solved, then it stops with the time limit and a finite iterate
  const NtgResult r = solver.Solve(1e-9);
  EXPECT_EQ(r.status, NtgStatus::kTimeLimit) << r.message;
  EXPECT_TRUE(solver.variables().allFinite());
  // And with the budget lifted, it converges
  EXPECT_TRUE(solver.Solve(0.0).ok());
}

}  // namespace
}  // namespace harrier::ntg
