splatcast_add_test(NAME rooms_test SOURCES room_model_test.cpp DEPS splatcast::rooms)
