// The calibration reader (OpenCV YAML: M1 D1 M2 D2 R T ...) on arbitrary bytes. A file it reads
// must give finite cameras and a rotation; anything else must be refused with a sentence that
// names the file. Checks, besides "no crash, leak or UB", exactly that.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "common/camera/stereo_rig.h"
#include "tests/fuzz/fuzz_input_file.h"

namespace {

[[noreturn]] void Fail(const std::string& what) {
  std::fprintf(stderr, "calibration_yaml_fuzzer: %s\n", what.c_str());
  std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = rover::fuzz::WriteInputFile(data, size, ".yml");
  const rover::StatusOr<rover::StereoRig> rig = rover::ReadStereoRigYaml(path);
  if (!rig.ok()) {
    if (rig.status().message().find(path) == std::string::npos) {
      Fail("a refusal that does not name the file: " + rig.status().message());
    }
    return 0;
  }
  if (!rig->left.K().allFinite() || !rig->right.K().allFinite() || !rig->R_right_left.allFinite() ||
      !rig->T_right_left_m.allFinite() || !(rig->left.width() > 0) || !(rig->left.height() > 0)) {
    Fail("a calibration read with non-finite or empty cameras");
  }
  return 0;
}
