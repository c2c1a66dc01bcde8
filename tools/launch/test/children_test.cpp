#include "children.hpp"

#include <gtest/gtest.h>
#include <sys/mman.h>
#include <fcntl.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace harrier::launch {
namespace {

// A data-sharing segment's name for a writer of a participant of process `pid`, as Fast
// DDS 2.9 names it (bytes 4-5 of the GUID prefix: the pid's low 16 bits, little-endian).
std::string SegmentName(int pid, const char* rest = "a1.b2.00.00.00.00_0.0.1.3") {
  char name[96];
  std::snprintf(name, sizeof(name), "fast_datasharing_01.0f.78.fd.%02x.%02x.%s", pid & 0xff,
                (pid >> 8) & 0xff, rest);
  return name;
}

// Maps the file's first byte, as a process maps a segment it uses; MAP_FAILED on failure.
void* MapFirstByte(const std::string& path) {
  const int fd = open(path.c_str(), O_RDWR);
  if (fd < 0) return MAP_FAILED;
  void* map = mmap(nullptr, 1, PROT_READ, MAP_SHARED, fd, 0);
  close(fd);
  return map;
}

TEST(SegmentPidBitsTest, ReadsThePidBitsOfADataSharingSegment) {
  EXPECT_EQ(SegmentPidBits(SegmentName(20640)), 20640);
  EXPECT_EQ(SegmentPidBits("sem." + SegmentName(20640)), 20640);
  EXPECT_EQ(SegmentPidBits(SegmentName(70000)), 70000 & 0xffff);
  EXPECT_EQ(SegmentPidBits("fastrtps_port7411"), -1);
  EXPECT_EQ(SegmentPidBits("fast_datasharing_01.0f.zz.fd.a0.50"), -1);
  EXPECT_EQ(SegmentPidBits("fast_datasharing_"), -1);
}

TEST(RemoveSegmentsOfTest, RemovesOnlyTheEndedProcesssSegmentsThatNobodyUses) {
  const std::string dir = testing::TempDir() + "/shm_" + std::to_string(getpid());
  std::filesystem::create_directories(dir);
  // A pid that is not alive but shares this process's low 16 bits.
  const int dead = getpid() + 0x10000;
  const auto touch = [&](const std::string& name) {
    std::ofstream(dir + "/" + name) << "x";
    return dir + "/" + name;
  };
  const std::string mine = touch(SegmentName(dead));
  const std::string mine_sem = touch("sem." + SegmentName(dead, "c3.d4.00.00.00.00_0.0.2.4"));
  const std::string other = touch(SegmentName(dead + 1));
  const std::string transport = touch("fastrtps_port7411");
  // A live process (this one) that shares the dead one's pid bits and has its segment
  // mapped: never touched
  const std::string live = touch(SegmentName(dead, "e5.f6.00.00.00.00_0.0.3.3"));
  void* map = MapFirstByte(live);
  ASSERT_NE(map, MAP_FAILED);

  EXPECT_EQ(RemoveSegmentsOf(dead, dir), 2);
  EXPECT_FALSE(std::filesystem::exists(mine));
  EXPECT_FALSE(std::filesystem::exists(mine_sem));
  EXPECT_TRUE(std::filesystem::exists(other));
  EXPECT_TRUE(std::filesystem::exists(transport));
  EXPECT_TRUE(std::filesystem::exists(live));
  munmap(map, 1);
  // Unmapped, it is the dead process's leftover like the others
  EXPECT_EQ(RemoveSegmentsOf(dead, dir), 1);
  std::filesystem::remove_all(dir);
}

// The other side of a dead process's segment (a live writer notifying its reader, here this
// process, whose pid bits differ) keeps its mapping: the name goes all the same.
TEST(RemoveSegmentsOfTest, ASegmentMappedOnlyByThePeerSideIsRemoved) {
  const std::string dir = testing::TempDir() + "/shm_peer_" + std::to_string(getpid());
  std::filesystem::create_directories(dir);
  const int dead = getpid() ^ 0x5a5a;  // other low bits than this process's
  const std::string reader = dir + "/" + SegmentName(dead, "a1.b2.00.00.00.00_0.0.5.4");
  std::ofstream(reader) << "x";
  void* map = MapFirstByte(reader);
  ASSERT_NE(map, MAP_FAILED);
  EXPECT_EQ(RemoveSegmentsOf(dead, dir), 1);
  EXPECT_FALSE(std::filesystem::exists(reader));
  EXPECT_EQ(*static_cast<const char*>(map), 'x');  // the mapping stays valid
  munmap(map, 1);
  std::filesystem::remove_all(dir);
}

// The kernel names a mapping by its resolved path: a directory given through a symbolic
// link (a /dev/shm linked to /run/shm) must still see the live mapping.
TEST(RemoveSegmentsOfTest, SeesALiveMappingThroughALinkedDirectory) {
  const std::string base = testing::TempDir() + "/shm_link_" + std::to_string(getpid());
  const std::string real = base + "/real";
  const std::string link = base + "/link";
  std::filesystem::create_directories(real);
  std::filesystem::create_directory_symlink(real, link);
  const int dead = getpid() + 0x10000;  // shares this process's low 16 bits
  const std::string live = real + "/" + SegmentName(dead);
  std::ofstream(live) << "x";
  void* map = MapFirstByte(live);
  ASSERT_NE(map, MAP_FAILED);
  EXPECT_EQ(RemoveSegmentsOf(dead, link), 0);
  EXPECT_EQ(RemoveSegmentsOf(dead, link + "/"), 0);
  EXPECT_TRUE(std::filesystem::exists(live));
  munmap(map, 1);
  EXPECT_EQ(RemoveSegmentsOf(dead, link), 1);
  EXPECT_FALSE(std::filesystem::exists(live));
  std::filesystem::remove_all(base);
}

}  // namespace
}  // namespace harrier::launch
