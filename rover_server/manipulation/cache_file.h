#pragma once

#include <string>

#include "common/status/status.h"
#include "proto/segmentation.pb.h"

namespace rover {

// The sample cache's record on disk, beside the server's state: an 8-byte magic "LSRCACHE", a
// little-endian uint32 format version, a uint64 payload length, a CRC-32 of the payload, then the
// SampleCacheRecord. A reader can therefore tell a truncated, corrupted or other-version file from
// a good one, which a bare protobuf (that parses a truncated prefix as a smaller message) cannot.
inline constexpr unsigned kCacheFileVersion = 1;

// Writes `record` to `path` atomically: a temporary file beside it, flushed to the disk, renamed
// over the old one. A crash leaves the old record or the new one, never half of one.
Status WriteCacheFile(const std::string& path, const proto::SampleCacheRecord& record);

// Reads the record. Errors say which: the file is missing, unreadable, not a cache file, from
// another format version, truncated (with the byte counts) or corrupted (the checksum).
StatusOr<proto::SampleCacheRecord> ReadCacheFile(const std::string& path);

// Opens the cache record for a server starting up. A missing file with `create_if_missing` is a
// fresh cache: an empty record is written at once (so a path that cannot be written fails now, not
// at the first deposit). Any other failure to read moves the bad file aside to `path`.bad-N (the
// first N free), so that nothing overwrites it, and returns the reason naming both paths; the
// caller decides whether to go on (nothing is lost: the bad file is kept as it was).
StatusOr<proto::SampleCacheRecord> OpenCacheFile(const std::string& path, bool create_if_missing,
                                                 double volume_m3);

}  // namespace rover
