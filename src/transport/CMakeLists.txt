splatcast_add_module(NAME transport
  SOURCES websocket_server.cpp http_static.cpp
  PUBLIC_DEPS splatcast::core
  PRIVATE_DEPS websockets_shared)
