// Minimal checks of the skeleton model's validation; the kinematics and torque suites
// live in their own files.
#include <gtest/gtest.h>

#include "halfjoint/errors.hpp"
#include "halfjoint/skeleton.hpp"

using namespace halfjoint;

TEST(SkeletonModel, RejectsBadBones) {
  Skeleton sk;
  BoneSpec root{"root", -1, Vec3::Zero(), Vec3(0, 0, 1), {Vec3::UnitX()}, {}, 1.0, 0.5};
  EXPECT_EQ(sk.add_bone(root), 0);
  BoneSpec dup = root;
  EXPECT_THROW(sk.add_bone(dup), Error);
  BoneSpec zero{"zero", 0, Vec3(0, 0, 1), Vec3(0, 0, 1), {}, {}, 1.0, 0.5};
  EXPECT_THROW(sk.add_bone(zero), Error);
  BoneSpec late{"late", 5, Vec3(0, 0, 1), Vec3(0, 0, 2), {}, {}, 1.0, 0.5};
  EXPECT_THROW(sk.add_bone(late), Error);
  BoneSpec heavy{"neg", 0, Vec3(0, 0, 1), Vec3(0, 0, 2), {}, {}, -1.0, 0.5};
  EXPECT_THROW(sk.add_bone(heavy), Error);
  EXPECT_EQ(sk.bone_count(), 1);
  EXPECT_EQ(sk.dof_count(), 1);
}

TEST(SkeletonModel, SubtreeIntervals) {
  Skeleton sk;
  sk.add_bone({"a", -1, Vec3::Zero(), Vec3(0, 0, 1), {}, {}, 0.0, 0.5});
  sk.add_bone({"b", 0, Vec3(0, 0, 1), Vec3(0, 0, 2), {}, {}, 0.0, 0.5});
  sk.add_bone({"c", 0, Vec3(0, 0, 1), Vec3(1, 0, 1), {}, {}, 0.0, 0.5});
  sk.add_bone({"d", 1, Vec3(0, 0, 2), Vec3(0, 0, 3), {}, {}, 0.0, 0.5});
  EXPECT_TRUE(sk.in_subtree(0, 3));
  EXPECT_TRUE(sk.in_subtree(1, 3));
  EXPECT_FALSE(sk.in_subtree(2, 3));
  EXPECT_FALSE(sk.in_subtree(3, 1));
  EXPECT_TRUE(sk.in_subtree(2, 2));
}
