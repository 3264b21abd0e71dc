// A throwaway PostgreSQL cluster for the fleet tests and the bench: initdb
// into a fresh temporary directory, a server on 127.0.0.1 (a free port) and a
// unix socket in that directory, stopped and deleted by the destructor.
// Run as root (CI), the server runs as `nobody` (initdb refuses root) with
// the directory given to that user (runuser, util-linux).
//
// Speed over durability where no test depends on it: fsync off (a killed
// server still keeps every commit: the OS has the pages), synchronous_commit
// stays on (a COMMIT that returned is in the WAL: the kill tests rely on it).
// Authentication: trust (the tests check privileges of roles, not
// passwords). Thread safety: one owner thread; url() may be read from any.
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <pwd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

#include "ypsrig/results/pg.hpp"

namespace ypsrig::testing {

class PgCluster {
 public:
  // The server's binaries (YPSRIG_PG_BIN from CMake: the directory of
  // initdb); empty when PostgreSQL is not installed.
  static std::string bin_dir() {
#ifdef YPSRIG_PG_BIN
    return YPSRIG_PG_BIN;
#else
    return "";
#endif
  }
  static bool available() {
    return !bin_dir().empty() && std::filesystem::exists(bin_dir() + "/initdb");
  }

  PgCluster() {
    char tmpl[] = "/tmp/ypsrig-pg-XXXXXX";
    if (!::mkdtemp(tmpl)) throw std::runtime_error("mkdtemp failed");
    dir_ = tmpl;
    if (::geteuid() == 0) {
      const passwd* pw = ::getpwnam("nobody");
      if (!pw) throw std::runtime_error("running as root and there is no user nobody");
      if (::chown(dir_.c_str(), pw->pw_uid, pw->pw_gid) != 0)
        throw std::runtime_error("cannot give " + dir_ + " to nobody");
      as_user_ = "runuser -u nobody -- ";
    }
    port_ = free_port();
    sh(as_user_ + bin_dir() + "/initdb -D " + data() + " -U postgres -A trust --no-sync -E UTF8 " +
           "--locale=C > " + dir_ + "/initdb.log 2>&1",
       "initdb");
    start();
  }
  ~PgCluster() {
    if (running_)
      (void)std::system((as_user_ + pg_ctl() + " -m immediate -w stop >/dev/null 2>&1").c_str());
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  PgCluster(const PgCluster&) = delete;
  PgCluster& operator=(const PgCluster&) = delete;

  void start() {
    sh(as_user_ + pg_ctl() + " -l " + dir_ + "/server.log -w -t 60 -o \"-p " +
           std::to_string(port_) + " -k " + dir_ +
           " -c listen_addresses=127.0.0.1 -c fsync=off -c max_connections=60\" start" +
           " >/dev/null 2>&1",
       "pg_ctl start");
    running_ = true;
  }
  // immediate: the postmaster and every backend die at once (SIGQUIT), as
  // in a crash; open transactions are lost, committed ones are not.
  void stop(bool immediate) {
    sh(as_user_ + pg_ctl() + (immediate ? " -m immediate" : " -m fast") +
           " -w stop >/dev/null 2>&1",
       "pg_ctl stop");
    running_ = false;
  }

  int port() const {
    return port_;
  }
  std::string url(const std::string& user, const std::string& db, int port = 0) const {
    return "postgresql://" + user + "@127.0.0.1:" + std::to_string(port ? port : port_) + "/" + db;
  }
  // SQL as the superuser `postgres` (roles, databases).
  void admin(const std::string& sql, const std::string& db = "postgres") const {
    auto u = results::parse_server_url(url("postgres", db));
    auto c = results::Connection::open(*u);
    if (!c) throw std::runtime_error(c.error().message);
    if (auto r = c->exec(sql); !r) throw std::runtime_error(r.error().message);
  }
  std::string log() const {
    std::ifstream in(dir_ + "/server.log");
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }

  static int free_port() {
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t n = sizeof a;
    if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 ||
        ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &n) != 0) {
      ::close(fd);
      throw std::runtime_error("no free loopback port");
    }
    ::close(fd);
    return ntohs(a.sin_port);
  }

 private:
  std::string data() const {
    return dir_ + "/data";
  }
  std::string pg_ctl() const {
    return bin_dir() + "/pg_ctl -D " + data();
  }
  void sh(const std::string& cmd, const std::string& what) const {
    if (std::system(cmd.c_str()) != 0)
      throw std::runtime_error(what + " failed (see " + dir_ + "): " + cmd);
  }
  std::string dir_, as_user_;
  int port_ = 0;
  bool running_ = false;
};

}  // namespace ypsrig::testing
