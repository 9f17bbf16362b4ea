// The sample cache's record on disk: a round trip through a restart, and every way a file can be
// bad (missing, truncated, another version, corrupted) giving a clear error with the file kept.
#include "rover_server/manipulation/cache_file.h"

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include <gtest/gtest.h>

#include "rover_server/manipulation/cache_model.h"
#include "rover_server/manipulation/manipulation_options.h"

namespace rover {
namespace {

namespace fs = std::filesystem;

std::string FreshPath(const std::string& name) {
  // Named so that no directory says what an error message must (the messages carry the path).
  const fs::path dir = fs::path(::testing::TempDir()) / ("cache_file_test_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return (dir / "sample_cache.lsrcache").string();
}

std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << bytes;
}

proto::SampleCacheRecord TwoSamples() {
  proto::SampleCacheRecord r;
  r.set_used_m3(12e-6);
  r.set_volume_m3(250e-6);
  auto* a = r.add_samples();
  a->set_sample_id(3);
  a->set_h(0.31);
  a->set_v(0.22);
  a->set_d(0.05);
  a->set_area_px(140);
  a->set_volume_m3(8e-6);
  a->mutable_found_world_m()->set_x(1.5);
  a->set_found_time_s(42.0);
  a->set_close_up_png(std::string("\x89PNG\r\n\x1a\n-not-really", 19));
  r.add_samples()->set_sample_id(4);
  return r;
}

TEST(CacheFileTest, RoundTripKeepsEveryField) {
  const std::string path = FreshPath("round_trip");
  ASSERT_TRUE(WriteCacheFile(path, TwoSamples()).ok());
  auto back = ReadCacheFile(path);
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->SerializeAsString(), TwoSamples().SerializeAsString());
  EXPECT_FALSE(fs::exists(path + ".tmp"));  // renamed into place
}

TEST(CacheFileTest, TruncatedFileIsAnErrorAndIsKeptAside) {
  const std::string path = FreshPath("short");
  ASSERT_TRUE(WriteCacheFile(path, TwoSamples()).ok());
  const std::string whole = ReadBytes(path);
  WriteBytes(path, whole.substr(0, whole.size() - 5));
  auto read = ReadCacheFile(path);
  ASSERT_FALSE(read.ok());
  EXPECT_NE(read.status().message().find("truncated"), std::string::npos) << read.status().message();
  auto opened = OpenCacheFile(path, true, 250e-6);
  ASSERT_FALSE(opened.ok());
  EXPECT_NE(opened.status().message().find(path + ".bad-1"), std::string::npos) << opened.status().message();
  // Nothing lost: the bad file is kept as it was, byte for byte.
  EXPECT_EQ(ReadBytes(path + ".bad-1"), whole.substr(0, whole.size() - 5));
  EXPECT_FALSE(fs::exists(path));
}

TEST(CacheFileTest, AnotherVersionIsAnErrorThatSaysSo) {
  const std::string path = FreshPath("v7");
  ASSERT_TRUE(WriteCacheFile(path, TwoSamples()).ok());
  std::string bytes = ReadBytes(path);
  bytes[8] = 7;  // the version's low byte
  WriteBytes(path, bytes);
  auto read = ReadCacheFile(path);
  ASSERT_FALSE(read.ok());
  EXPECT_NE(read.status().message().find("version 7"), std::string::npos) << read.status().message();
}

TEST(CacheFileTest, CorruptedPayloadFailsTheChecksum) {
  const std::string path = FreshPath("flip");
  ASSERT_TRUE(WriteCacheFile(path, TwoSamples()).ok());
  std::string bytes = ReadBytes(path);
  bytes[bytes.size() - 3] ^= 0x40;
  WriteBytes(path, bytes);
  auto read = ReadCacheFile(path);
  ASSERT_FALSE(read.ok());
  EXPECT_NE(read.status().message().find("checksum"), std::string::npos) << read.status().message();
  WriteBytes(path, "hello, world, this is no cache");
  read = ReadCacheFile(path);
  ASSERT_FALSE(read.ok());
  EXPECT_NE(read.status().message().find("not a cache file"), std::string::npos) << read.status().message();
}

TEST(CacheFileTest, MissingFileIsAnErrorUnlessANewCacheIsWanted) {
  const std::string path = FreshPath("absent");
  auto read = ReadCacheFile(path);
  ASSERT_FALSE(read.ok());
  EXPECT_NE(read.status().message().find("missing"), std::string::npos);
  EXPECT_FALSE(OpenCacheFile(path, false, 250e-6).ok());
  auto created = OpenCacheFile(path, true, 250e-6);
  ASSERT_TRUE(created.ok()) << created.status().message();
  EXPECT_EQ(created->samples_size(), 0);
  EXPECT_TRUE(ReadCacheFile(path).ok());  // written at once
}

TEST(CacheModelTest, DepositsSurviveARestartOfTheModel) {
  const std::string path = FreshPath("restart");
  const proto::SampleCacheOptions options = DefaultManipulationOptions().cache();
  {
    CacheModel cache(options);
    ASSERT_TRUE(cache.AttachFile(path, true).ok());
    ASSERT_TRUE(cache.Deposit(5, 0.03).ok());
    proto::CachedSampleRecord details;
    details.set_h(0.4);
    details.set_area_px(120);
    details.set_volume_m3(1.0);  // the segmentation's guess does not replace the grasp's measure
    ASSERT_TRUE(cache.Annotate(5, details).ok());
    EXPECT_FALSE(cache.Annotate(6, details).ok());
    ASSERT_TRUE(cache.Deposit(9, 0.02).ok());
  }
  CacheModel restarted(options);
  EXPECT_EQ(restarted.fraction_full(), 0.0);
  ASSERT_TRUE(restarted.AttachFile(path, true).ok());
  EXPECT_EQ(restarted.sample_ids(), (std::vector<std::uint32_t>{5, 9}));
  CacheModel fresh(options);
  EXPECT_NEAR(restarted.fraction_full(),
              (fresh.BulkVolumeM3(0.03) + fresh.BulkVolumeM3(0.02)) / options.volume_m3(), 1e-12);
  const proto::SampleCacheRecord r = restarted.record();
  EXPECT_DOUBLE_EQ(r.samples(0).h(), 0.4);
  EXPECT_EQ(r.samples(0).area_px(), 120u);
  EXPECT_LT(r.samples(0).volume_m3(), 1e-4);
}

TEST(CacheModelTest, ABadRecordLeavesTheModelEmptyAndTheFileAside) {
  const std::string path = FreshPath("attach");
  WriteBytes(path, "LSRCACHE\x01");
  CacheModel cache(DefaultManipulationOptions().cache());
  Status s = cache.AttachFile(path, true);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("truncated"), std::string::npos) << s.message();
  EXPECT_TRUE(fs::exists(path + ".bad-1"));
  // Not attached: a deposit does not overwrite anything on disk.
  ASSERT_TRUE(cache.Deposit(1, 0.02).ok());
  EXPECT_FALSE(fs::exists(path));
}

}  // namespace
}  // namespace rover
