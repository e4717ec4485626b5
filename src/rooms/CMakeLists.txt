# The session layer: sessions, joins, roles, manual-control ownership, rate limits and coalesced
# room state, as plain C++ on an injected clock (no sockets, no protobuf).
splatcast_add_module(NAME rooms
  SOURCES rate_limit.cpp room_model.cpp
  PUBLIC_DEPS splatcast::core
  PRIVATE_DEPS splatcast::auth)
