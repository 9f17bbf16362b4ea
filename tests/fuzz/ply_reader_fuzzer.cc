// The PLY reader (rover_lab register's clouds) on arbitrary bytes: ASCII and both binary
// encodings. A file it reads must give at least one vertex, every coordinate finite; anything else
// must be refused with a sentence that names the file. Checks, besides "no crash, leak, UB or
// hang", exactly that.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "rover_server/lab/ply_reader.h"
#include "tests/fuzz/fuzz_input_file.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = rover::fuzz::WriteInputFile(data, size, ".ply");
  const rover::StatusOr<std::vector<Eigen::Vector3f>> points = rover::ReadPlyVertices(path);
  if (!points.ok() && points.status().message().find(path) == std::string::npos) {
    std::fprintf(stderr, "ply_reader_fuzzer: a refusal that does not name the file: %s\n",
                 points.status().message().c_str());
    std::abort();
  }
  if (points.ok() && points->empty()) {
    std::fprintf(stderr, "ply_reader_fuzzer: a file read with no vertices\n");
    std::abort();
  }
  if (points.ok()) {
    for (const Eigen::Vector3f& p : *points) {
      if (!p.allFinite()) {
        std::fprintf(stderr, "ply_reader_fuzzer: a file read with a non-finite vertex\n");
        std::abort();
      }
    }
  }
  return 0;
}
