#include "rover_server/server/authority.h"

#include <gtest/gtest.h>

namespace rover {
namespace {

TEST(AuthorityRegistryTest, FirstRequesterGetsAuthorityOthersObserve) {
  AuthorityRegistry authority;
  EXPECT_TRUE(authority.RequestIfFree(1));
  EXPECT_FALSE(authority.RequestIfFree(2));
  EXPECT_EQ(authority.Holder(), 1u);
}

TEST(AuthorityRegistryTest, TakeWithoutForceIsRefusedWhileHeld) {
  AuthorityRegistry authority;
  authority.RequestIfFree(1);
  EXPECT_EQ(authority.Take(2, false), AuthorityRegistry::kRefused);
  EXPECT_EQ(authority.Holder(), 1u);
  EXPECT_EQ(authority.Take(2, true), 1u);
  EXPECT_EQ(authority.Holder(), 2u);
}

TEST(AuthorityRegistryTest, OnlyTheHolderCanRelease) {
  AuthorityRegistry authority;
  authority.RequestIfFree(3);
  EXPECT_FALSE(authority.Release(4));
  EXPECT_TRUE(authority.Release(3));
  EXPECT_EQ(authority.Holder(), AuthorityRegistry::kNobody);
  EXPECT_EQ(authority.Take(4, false), AuthorityRegistry::kNobody);
}

}  // namespace
}  // namespace rover
