// The allocation trap itself must see allocations, or every "never allocates" test is void.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <memory>
#include <vector>

#include "alloc_trap.hpp"

TEST(AllocationTrap, SeesOperatorNewAndEigenHeapAndNothingElse) {
  {
    cdhd::test::AllocationTrap trap;
    auto p = std::make_unique<int>(3);
    EXPECT_EQ(trap.count(), 1u);
    Eigen::MatrixXd m(20, 20);
    m.setOnes();
    EXPECT_EQ(trap.count(), 2u);
    std::vector<double> v;
    v.reserve(100);
    EXPECT_EQ(trap.count(), 3u);
  }
  cdhd::test::AllocationTrap trap;
  Eigen::Matrix<double, 8, 7> a = Eigen::Matrix<double, 8, 7>::Ones();
  Eigen::Matrix<double, 7, 7> b = a.transpose() * a;
  EXPECT_GT(b(0, 0), 0.0);
  EXPECT_EQ(trap.count(), 0u);
}
