#include "phone_setup.h"

#include <arpa/inet.h>
#include <ifaddrs.h>
#include <netinet/in.h>

#include <splatcast/core/log.h>

namespace splatcast::server {

std::vector<std::string> LanAddresses() {
  std::vector<std::string> out;
  ifaddrs *list = nullptr;
  if (getifaddrs(&list) != 0)
    return out;
  for (ifaddrs *i = list; i; i = i->ifa_next) {
    if (!i->ifa_addr || i->ifa_addr->sa_family != AF_INET)
      continue;
    char buf[INET_ADDRSTRLEN];
    inet_ntop(AF_INET, &reinterpret_cast<sockaddr_in *>(i->ifa_addr)->sin_addr,
              buf, sizeof(buf));
    if (std::string(buf).rfind("127.", 0) != 0)
      out.push_back(buf);
  }
  freeifaddrs(list);
  return out;
}

std::vector<std::string> PhoneHosts(const ServerConfig &config,
                                    const ListenerConfig &listener,
                                    const std::vector<std::string> &lan) {
  if (!config.advertise_host.empty())
    return {config.advertise_host};
  const std::string &a = listener.address;
  if (!a.empty() && a != "0.0.0.0" && a != "::" && a != "[::]")
    return {a};
  return lan;
}

std::string AppName(const std::string &protocol) {
  if (protocol == "facecap")
    return "Face Cap";
  if (protocol == "livelink")
    return "Live Link Face";
  if (protocol == "ifacialmocap")
    return "iFacialMocap";
  if (protocol == "vmc")
    return "VMC";
  return protocol;
}

std::string ListenerSummary(const ServerConfig &config) {
  std::string out;
  for (const auto &l : config.listeners) {
    out += fmt::format(
        "  {:<14} UDP {}:{:<5} -> {}\n", AppName(l.protocol), l.address, l.port,
        l.avatar.empty() ? std::string("no avatar (per-sender bindings only)")
                         : "avatar '" + l.avatar + "'");
  }
  return out;
}

std::string DefaultPortsHelp() {
  std::string out =
      "Mocap UDP ports of --demo (set yours with ingest.listeners[]):";
  for (const auto &l : DemoConfig().listeners) {
    out += fmt::format(" {} {},", AppName(l.protocol), l.port);
  }
  out.back() = '.';
  return out;
}

} // namespace splatcast::server
