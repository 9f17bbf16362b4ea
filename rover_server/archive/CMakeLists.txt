# The mission archive: every envelope in and out, the command history and the rover's persistent
# state in one SQLite file per server run (docs/archive.md).
find_package(SQLite3 REQUIRED)
add_library(rover_archive archive_writer.cc archive_reader.cc archive_schema.cc archive_names.cc
            archive_files.cc sqlite_db.cc)
target_link_libraries(rover_archive PUBLIC rover_proto common_framing common_status SQLite::SQLite3
                      Threads::Threads)
