rover_add_test(NAME cli_steps_test SOURCES cli_steps_test.cc LIBS ground_cli_steps)
