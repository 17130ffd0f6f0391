// The sonar mapping pipeline along a simulated pass over a flat wall: the map
// lies on the wall, grows as the sonar moves, and malformed pings are counted.

#include <cmath>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "hull_modelling/sim/basic_worlds.h"
#include "hull_modelling/sim/ray_caster.h"
#include "hull_modelling/sim/sonar.h"
#include "hull_modelling/sim/sonar_ping.h"
#include "hull_modelling/sonar/sonar_mapper.h"

using namespace hull_modelling;

namespace {}  // namespace

TEST(SonarMapper, APassAlongAWallMapsTheWall) {
  // The wall x = 1.2 of the world; the sonar 1.2 m off it, looking at it, moving
  // 2 m along it (y) in 40 pings, tilted 5 degrees down.
  const sim::World world = sim::wallWorld(1.2);
  const sim::RayCaster caster(world);
  const sim::SonarSimulator simulator(caster, sim::SonarConfig());
  sonar::SonarMapper mapper;
  size_t previous = 0;
  for (int k = 0; k < 40; ++k) {
    const Eigen::Vector3d forward(1.0, 0.0, -std::tan(5.0 * M_PI / 180.0));
    const Eigen::Isometry3d pose =
        sim::sonarPose({0.0, 0.05 * k, 0.0}, forward, Eigen::Vector3d::UnitZ());
    const sonar::PingResult r =
        mapper.process(sim::toSonarPing(simulator.ping(pose, 100 + k)), pose);
    ASSERT_TRUE(r.used) << r.error;
    for (const Eigen::Vector3f& p : r.points) {
      // The zero-elevation bound at range r: r sin(10 deg), here at most ~0.4 m
      // for the beams at the edge of the 130-degree fan.
      EXPECT_LT(std::abs(p.x() - 1.2f), 0.45f);
    }
    EXPECT_GE(mapper.map().occupiedCount(), previous);
    previous = mapper.map().occupiedCount();
  }
  EXPECT_EQ(mapper.pingsUsed(), 40u);
  // Precision: the occupied voxels within one voxel (0.1 m) of the wall, most of
  // them; the fan's edges reach 2.8 m along the wall where the flat-hull
  // assumption errs most.
  size_t near = 0;
  const std::vector<sonar::OccupiedVoxel> voxels = mapper.map().occupiedVoxels();
  std::set<int> along;  // the 0.1 m cells along the wall (y) that hold a voxel
  for (const sonar::OccupiedVoxel& v : voxels) {
    near += std::abs(v.centre.x() - 1.2f) <= 0.1f;
    along.insert(static_cast<int>(std::floor(v.centre.y() / 0.1f)));
  }
  EXPECT_GE(near, 0.9 * voxels.size());
  // Completeness: the zero-elevation line of the fan (+/-65 degrees) slides
  // along the wall from y = -1.2 tan 65 to 1.95 + 1.2 tan 65 (7.1 m); the edge
  // beams meet it 65 degrees off its normal, so most of it, not all.
  const double swath = 1.95 + 2.0 * 1.2 * std::tan(65.0 * M_PI / 180.0);
  EXPECT_GE(along.size() * 0.1, 0.8 * swath);
  EXPECT_GE(mapper.map().coverageArea(), 0.8 * swath * 0.1);
}

TEST(SonarMapper, MalformedPingsAndMissingPosesAreCountedNotThrown) {
  sonar::SonarMapper mapper;
  sonar::Ping bad;
  bad.beam_count = 2;
  bad.beam_directions = {Eigen::Vector3f(0, 0, 1), Eigen::Vector3f(0, 0, 1)};
  bad.ranges = {1.0f};
  bad.data = {1, 2, 3};  // 3 bytes for 1 x 2 uint8 samples
  const sonar::PingResult r = mapper.process(bad, Eigen::Isometry3d::Identity());
  EXPECT_FALSE(r.used);
  EXPECT_NE(r.error.find("3 bytes of data"), std::string::npos) << r.error;
  bad.data.pop_back();
  Eigen::Isometry3d nan_pose = Eigen::Isometry3d::Identity();
  nan_pose.translation().x() = std::nan("");
  EXPECT_FALSE(mapper.process(bad, nan_pose).used);
  mapper.skip(sonar::SkipReason::kNoPose);
  EXPECT_EQ(mapper.skipped(sonar::SkipReason::kMalformed), 2u);
  EXPECT_EQ(mapper.summary(), "0 pings used, 3 skipped (2 malformed, 1 no pose)");
  EXPECT_TRUE(mapper.process(bad, Eigen::Isometry3d::Identity()).used);
  mapper.reset();
  EXPECT_EQ(mapper.summary(), "0 pings used, 0 skipped");
}
