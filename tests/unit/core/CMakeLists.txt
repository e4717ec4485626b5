splatcast_add_test(NAME core_test SOURCES result_test.cpp file_test.cpp token_bucket_test.cpp DEPS splatcast::core)
