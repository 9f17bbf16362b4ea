// The world loader on arbitrary text: the input is a World text file (what --world names), loaded
// and built as the simulator builds it, random fill included. A world that builds must have every
// rock inside sane bounds; a world that does not must be refused with a sentence. Checks, besides
// "no crash, leak, UB or hang", exactly that.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "rover_server/sim/world.h"
#include "tests/fuzz/fuzz_input_file.h"

namespace {

[[noreturn]] void Fail(const std::string& what) {
  std::fprintf(stderr, "world_fuzzer: %s\n", what.c_str());
  std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = rover::fuzz::WriteInputFile(data, size, ".textproto");
  const rover::StatusOr<rover::SimWorld> world = rover::SimWorld::LoadFile(path);
  if (!world.ok()) {
    if (world.status().message().empty()) Fail("a refusal without a sentence");
    return 0;
  }
  for (const rover::RockModel& rock : world->rocks()) {
    if (!rock.center_m.allFinite() || !rock.radii_m.allFinite() || !(rock.radii_m.minCoeff() > 0.0)) {
      Fail("a built world holds a rock with non-finite or non-positive geometry");
    }
  }
  // The surface is what the drive and the renderer read; sample it across the yard.
  for (int i = 0; i <= 4; ++i) {
    for (int j = 0; j <= 4; ++j) {
      const double x = world->size_x_m() * i / 4.0, y = world->size_y_m() * j / 4.0;
      if (!std::isfinite(world->SurfaceHeight(x, y)) || !world->GroundNormal(x, y).allFinite()) {
        Fail("a built world has a non-finite surface");
      }
    }
  }
  return 0;
}
