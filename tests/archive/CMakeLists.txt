rover_add_test(NAME archive_test SOURCES archive_writer_test.cc archive_cli_test.cc
  LIBS rover_archive ground_cli_archive LABELS archive)
rover_add_test(NAME server_archive_test SOURCES server_archive_test.cc
  LIBS rover_archive test_support LABELS archive integration)
