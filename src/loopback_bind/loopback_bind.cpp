// libdual_arm_htn_loopback_bind.so: preloaded (LD_PRELOAD) into the system's roscpp processes so
// that they listen on the loopback interface when ROS_IP (or ROS_HOSTNAME) is a loopback address.
//
// rospy and roscpp's TCPROS server already bind to 127.0.0.1 then, but roscpp's XML-RPC server
// binds to every interface whatever ROS_IP says (xmlrpcpp binds INADDR_ANY), and ROS 1 has no
// authentication: every node's parameters, topics and services would be offered to the network.
// This library replaces the "any" address of a bind() with the loopback address of its family, and
// only while ROS_HOSTNAME, else ROS_IP, names the loopback interface; any other bind() is passed on
// unchanged, so a user who sets ROS_IP to a real address gets ROS's usual behaviour.
#include <dlfcn.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <cstdlib>
#include <cstring>

namespace {

using BindFunction = int (*)(int, const sockaddr*, socklen_t);

// The address other nodes use to reach this process: ROS_HOSTNAME wins over ROS_IP, as in roscpp.
bool loopbackOnly() {
  const char* host = std::getenv("ROS_HOSTNAME");
  if (host == nullptr || *host == '\0') host = std::getenv("ROS_IP");
  if (host == nullptr) return false;
  return std::strncmp(host, "127.", 4) == 0 || std::strcmp(host, "localhost") == 0 ||
         std::strcmp(host, "::1") == 0;
}

BindFunction realBind() {
  static const BindFunction real = reinterpret_cast<BindFunction>(dlsym(RTLD_NEXT, "bind"));
  return real;
}

}  // namespace

extern "C" int bind(int fd, const sockaddr* addr, socklen_t len) noexcept {
  if (addr != nullptr && loopbackOnly()) {
    if (addr->sa_family == AF_INET && len >= sizeof(sockaddr_in)) {
      sockaddr_in local;
      std::memcpy(&local, addr, sizeof(local));
      if (local.sin_addr.s_addr == htonl(INADDR_ANY)) {
        local.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        return realBind()(fd, reinterpret_cast<const sockaddr*>(&local), sizeof(local));
      }
    } else if (addr->sa_family == AF_INET6 && len >= sizeof(sockaddr_in6)) {
      sockaddr_in6 local;
      std::memcpy(&local, addr, sizeof(local));
      if (std::memcmp(&local.sin6_addr, &in6addr_any, sizeof(in6_addr)) == 0) {
        local.sin6_addr = in6addr_loopback;
        return realBind()(fd, reinterpret_cast<const sockaddr*>(&local), sizeof(local));
      }
    }
  }
  return realBind()(fd, addr, len);
}
