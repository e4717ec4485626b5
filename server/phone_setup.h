// Where a phone sends its mocap: the addresses to type into the app, per
// listener, and the one-line summaries that `splatcastd --help` and the startup
// log print.
#pragma once

#include <string>
#include <vector>

#include "config.h"

namespace splatcast::server {

// This machine's non-loopback IPv4 addresses, from its interfaces (getifaddrs).
std::vector<std::string> LanAddresses();

// The hosts a phone can send to for `listener`: server.advertise_host when set,
// else the listener's bind address when it is not a wildcard, else `lan` (this
// machine's addresses).
std::vector<std::string> PhoneHosts(const ServerConfig &config,
                                    const ListenerConfig &listener,
                                    const std::vector<std::string> &lan);

// "Face Cap", "Live Link Face", "iFacialMocap", "VMC" for a listener protocol
// name.
std::string AppName(const std::string &protocol);

// One line per listener: "  facecap  Face Cap  UDP 9000 -> avatar 'demo'".
std::string ListenerSummary(const ServerConfig &config);

// The default mocap ports (DemoConfig's listeners), for --help.
std::string DefaultPortsHelp();

// The orbit distance the renderer uses when a client asks for 0 (the source's
// default framing), and the default vertical field of view, in metres and
// degrees.
inline constexpr float kDefaultOrbitDistance = 1.0f;
inline constexpr float kDefaultFovDeg = 20.0f;
inline float DefaultDistance(const AvatarConfig &a) {
  return a.camera_distance > 0 ? a.camera_distance : kDefaultOrbitDistance;
}

} // namespace splatcast::server
