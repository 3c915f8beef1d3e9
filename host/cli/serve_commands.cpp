// `soi sea publish SEA.soi DIR [--scene FILE] [--copy] [--no-verify]` and `soi sea serve ROOT
// [--port P] [--listen ADDR] [--workers N] [--work DIR]`: a sea laid out for a static web server
// and Debian's nginx serving it with range requests (host/serve, docs/serving.md).
#include <signal.h>

#include <cstdio>
#include <filesystem>
#include <memory>

#include "commands.hpp"
#include "soi/host/serve/nginx.hpp"
#include "soi/host/serve/publish.hpp"

namespace soi::cli {

namespace {

namespace fs = std::filesystem;

volatile bool g_stop = false;
void OnSignal(int) {
  g_stop = true;
}

struct PublishArgs {
  std::string sea, dir, scene;
  bool copy = false, no_verify = false;
};

void RunPublish(const PublishArgs& a) {
  serve::PublishOptions o;
  o.scene = a.scene;
  o.copy = a.copy;
  o.verify_blobs = !a.no_verify;
  auto s = serve::Publish(a.sea, a.dir, o);
  if (!s.ok()) Fail("sea publish", ExitCodeFor(s.status()), s.status().ToString());
  std::printf("published %s in %s: %zu images, %zu nodes, %.2f MB (%s), sha256 %s\n", a.sea.c_str(),
              a.dir.c_str(), s->images, s->nodes, static_cast<double>(s->bytes) / 1e6,
              s->linked ? "hard link" : "copy", s->sha256.substr(0, 16).c_str());
  std::printf("  manifest %s; scene %s\n", s->manifest.c_str(),
              s->scene.empty() ? "none (walkers name one with --scene)" : s->scene.c_str());
  std::printf("  serve it: soi sea serve %s   then: soi walk http://HOST:PORT/\n", a.dir.c_str());
}

struct ServeArgs {
  std::string root, listen = "127.0.0.1", work;
  int port = 8080, workers = 2;
};

void RunServe(const ServeArgs& a) {
  const char* cmd = "sea serve";
  serve::NginxOptions o;
  o.root = a.root;
  o.listen_address = a.listen;
  o.port = a.port;
  o.workers = a.workers;
  o.prefix = a.work.empty() ? fs::temp_directory_path() / ("soi-nginx-" + std::to_string(getpid()))
                            : fs::path(a.work);
  // The publications under ROOT: ROOT itself, or its folders.
  std::vector<std::string> seas;
  std::error_code ec;
  if (fs::is_regular_file(fs::path(a.root) / serve::kManifestName, ec)) seas.push_back("");
  if (fs::is_directory(a.root, ec)) {
    for (const auto& e : fs::directory_iterator(a.root, ec)) {
      if (fs::is_regular_file(e.path() / serve::kManifestName, ec))
        seas.push_back(e.path().filename().string());
    }
  }
  if (seas.empty()) {
    Fail(cmd, kExitCannotOpen,
         a.root + ": no published sea (sea.json) in it or its folders; run soi sea publish first");
  }
  auto server = serve::NginxServer::Start(o);
  if (!server.ok()) Fail(cmd, kExitCannotOpen, server.status().ToString());
  ::signal(SIGINT, OnSignal);
  ::signal(SIGTERM, OnSignal);
  std::printf("nginx (pid %d, %d workers) serves %s; logs in %s\n", (*server)->pid(), a.workers,
              a.root.c_str(), (o.prefix / "logs").c_str());
  for (const std::string& s : seas)
    std::printf("  soi walk %s/%s\n", (*server)->url().c_str(), s.c_str());
  std::printf("Ctrl-C stops it.\n");
  std::fflush(stdout);
  const int status = (*server)->Wait(&g_stop);
  if (!g_stop) Fail(cmd, kExitCannotOpen, "nginx exited (status " + std::to_string(status) + ")");
}

}  // namespace

void RegisterServeCommands(CLI::App& app) {
  CLI::App* sea = app.get_subcommand("sea");
  auto p = std::make_shared<PublishArgs>();
  CLI::App* pub = sea->add_subcommand(
      "publish", "Lay a container out for a static web server (sea.soi, scene.yaml, sea.json)");
  pub->add_option("container", p->sea, "container (.soi)")->required();
  pub->add_option("dir", p->dir, "the publication's directory (created)")->required();
  pub->add_option("--scene", p->scene,
                  "scene file to publish beside it (default: the container's source.scene_file)");
  pub->add_flag("--copy", p->copy, "copy the container (default: a hard link where possible)");
  pub->add_flag("--no-verify", p->no_verify, "skip the CRC check of every blob");
  pub->callback([p] { RunPublish(*p); });

  auto s = std::make_shared<ServeArgs>();
  CLI::App* srv = sea->add_subcommand(
      "serve", "Serve published seas with Debian's nginx (range requests, ETag, no gzip)");
  srv->add_option("root", s->root, "a publication, or a directory of publications")->required();
  srv->add_option("--port", s->port, "TCP port (0: a free one)")->check(CLI::Range(0, 65535));
  srv->add_option("--listen", s->listen, "IPv4 address to listen on");
  srv->add_option("--workers", s->workers, "nginx worker processes")->check(CLI::Range(1, 64));
  srv->add_option("--work", s->work,
                  "nginx's working directory (config, logs; default: a temp dir)");
  srv->callback([s] { RunServe(*s); });
}

}  // namespace soi::cli
