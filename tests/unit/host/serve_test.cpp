// A sea served over HTTP (host/serve): GIVEN a small gallery sea published with `soi sea
// publish`'s layout and Debian's nginx started on it with the repo's server block, WHEN a walker
// reads it by URL, THEN the directory and every blob are the file's own bytes, adjacent ranges
// share a request, a sea replaced on the server is refused rather than mixed, and the prefetcher
// over HTTP holds the same cut as over the file. AND a server that misbehaves on cue (503s, the
// whole file for a range, a body cut short, a stall, a wrong Content-Range, no ranges at all)
// gets retries where a retry can help and an error naming the URL and range where it cannot.
#include <gtest/gtest.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <thread>

#include "faulty_http_server.hpp"
#include "sea_test_capture.hpp"
#include "soi/host/prefetch/prefetch_source.hpp"
#include "soi/host/prefetch/sea_tree.hpp"
#include "soi/host/sea/container.hpp"
#include "soi/host/serve/http_source.hpp"
#include "soi/host/serve/nginx.hpp"
#include "soi/host/serve/publish.hpp"

namespace soi::serve {
namespace {

namespace fs = std::filesystem;

std::string ReadAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// One small sea for the whole suite: rendering and compressing it is most of the suite's time.
class Served : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = new fs::path(fs::temp_directory_path() / ("serve-test-" + std::to_string(getpid())));
    fs::remove_all(*root_);
    fs::create_directories(*root_ / "seas");
    const sea::testing::SmallCapture c = sea::testing::RenderGrid(6, 5, 0.1, 64);
    sea::CompressOptions co;
    co.tree.levels_per_reference = 3;
    container_ = new fs::path(*root_ / "grid.soi");
    ASSERT_TRUE(sea::Compress(c.Input(), co, *container_).ok());
  }
  static void TearDownTestSuite() {
    fs::remove_all(*root_);
    delete root_;
    delete container_;
  }
  void SetUp() override {
    if (!FindNginx().ok()) GTEST_SKIP() << FindNginx().status().ToString();
    PublishOptions po;
    po.scene = fs::path(SOI_SCENES_DIR) / "gallery.yaml";
    po.copy = true;  // the tests change the published bytes
    auto p = Publish(*container_, *root_ / "seas" / "grid", po);
    ASSERT_TRUE(p.ok()) << p.status().ToString();
    published_ = *p;
    NginxOptions no;
    no.root = *root_ / "seas";
    no.prefix = *root_ / "nginx";
    no.workers = 1;
    fs::remove(no.prefix / "logs" / "access.log");  // each test counts its own requests
    auto s = NginxServer::Start(no);
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    server_ = std::move(*s);
    url_ = server_->url() + "/grid";
  }
  // nginx logs a request after its reply has gone: the client may look before the line is
  // written, so this waits (2 s at most) until the log holds `requests` lines.
  AccessLogSummary Log(std::uint64_t requests) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(2);
    for (;;) {
      auto s = ReadAccessLog(server_->access_log());
      if (s.ok() && (s->requests >= requests || std::chrono::steady_clock::now() > deadline))
        return *s;
      if (!s.ok() && std::chrono::steady_clock::now() > deadline) {
        ADD_FAILURE() << s.status().ToString();
        return {};
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }

  static fs::path* root_;
  static fs::path* container_;
  PublishSummary published_;
  std::unique_ptr<NginxServer> server_;
  std::string url_;
};
fs::path* Served::root_ = nullptr;
fs::path* Served::container_ = nullptr;

TEST_F(Served, ThePublicationsManifestDescribesItsContainer) {
  const std::string text = ReadAll(published_.manifest);
  auto m = ParseManifest(text, published_.manifest.string());
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ((*m)["container"], "sea.soi");
  EXPECT_EQ((*m)["size"].get<std::uint64_t>(), fs::file_size(*container_));
  EXPECT_EQ((*m)["images"].get<std::size_t>(), 30u);
  EXPECT_EQ((*m)["scene"], "scene.yaml");
  EXPECT_EQ((*m)["sha256"].get<std::string>().size(), 64u);
  EXPECT_EQ(ReadAll(published_.container), ReadAll(*container_));
  // Nothing half written is left beside them.
  for (const auto& e : fs::directory_iterator(published_.manifest.parent_path()))
    EXPECT_EQ(e.path().string().find(".partial"), std::string::npos) << e.path();
}

TEST_F(Served, EveryBlobOverHttpIsTheFilesOwnBytes) {
  auto where = OpenSeaLocation(url_);
  ASSERT_TRUE(where.ok()) << where.status().ToString();
  EXPECT_TRUE(where->remote);
  EXPECT_EQ(where->container, url_ + "/sea.soi");
  ASSERT_FALSE(where->scene.empty());
  EXPECT_EQ(ReadAll(where->scene), ReadAll(fs::path(SOI_SCENES_DIR) / "gallery.yaml"));
  auto remote = sea::SeaFile::Open(where->source);
  ASSERT_TRUE(remote.ok()) << remote.status().ToString();
  auto local = sea::SeaFile::Open(*container_);
  ASSERT_TRUE(local.ok());
  const sea::SeaDirectory& rd = (*remote)->directory();
  ASSERT_EQ(rd.blobs().size(), (*local)->directory().blobs().size());
  for (std::size_t b = 0; b < rd.blobs().size(); ++b) {
    auto r = (*remote)->ReadBlob(static_cast<std::int32_t>(b));
    auto l = (*local)->ReadBlob(static_cast<std::int32_t>(b));
    ASSERT_TRUE(r.ok() && l.ok()) << r.status().ToString();
    EXPECT_EQ(*r, *l) << "blob " << b;
  }
  // The server's side: the HEAD, the header, the directory in one range, one range a blob.
  // The manifest, the scene, the HEAD, the header, the directory, one range a blob.
  AccessLogSummary log = Log(5 + rd.blobs().size());
  EXPECT_EQ(log.requests, 5 + rd.blobs().size());
  EXPECT_EQ(log.by_status[206], 2 + rd.blobs().size());
  EXPECT_EQ(log.ranged, 2 + rd.blobs().size());
  EXPECT_EQ(log.malformed, 0u);
  EXPECT_LE(log.connections, 3u) << "keep-alive: one connection a pooled handle";
}

TEST_F(Served, AdjacentRangesShareOneRequest) {
  auto src = HttpSource::Open(url_ + "/sea.soi");
  ASSERT_TRUE(src.ok()) << src.status().ToString();
  auto file = sea::SeaFile::Open(*container_);
  ASSERT_TRUE(file.ok());
  const auto& blobs = (*file)->directory().blobs();
  ASSERT_GE(blobs.size(), 10u);
  // Three blobs that follow each other in the file and one far away, asked for out of order.
  std::vector<sea::ByteRange> ranges{{blobs[9].offset, blobs[9].size},
                                     {blobs[1].offset, blobs[1].size},
                                     {blobs[0].offset, blobs[0].size},
                                     {blobs[2].offset, blobs[2].size}};
  HttpOptions narrow;
  narrow.merge_gap_bytes = 0;
  auto exact = HttpSource::Open(url_ + "/sea.soi", narrow);
  ASSERT_TRUE(exact.ok());
  auto got = (*exact)->ReadRanges(ranges);
  ASSERT_TRUE(got.ok()) << got.status().ToString();
  for (std::size_t k = 0; k < ranges.size(); ++k) {
    auto want = (*file)->ReadBlob(k == 0 ? 9 : k == 1 ? 1 : k == 2 ? 0 : 2);
    ASSERT_TRUE(want.ok());
    EXPECT_EQ((*got)[k], *want) << "range " << k;
  }
  EXPECT_EQ((*exact)->stats().ranges, 4u);
  // Blobs 0-2 touch: one request; blob 9 lies past them: another (unless it touches too).
  const bool nine_touches = blobs[9].offset == blobs[2].offset + blobs[2].size;
  EXPECT_EQ((*exact)->stats().requests, nine_touches ? 1u : 2u);
}

TEST_F(Served, ASeaReplacedOnTheServerIsRefusedNotMixed) {
  auto src = HttpSource::Open(url_ + "/sea.soi");
  ASSERT_TRUE(src.ok()) << src.status().ToString();
  ASSERT_FALSE((*src)->etag().empty());
  ASSERT_TRUE((*src)->Read(0, 96).ok());
  // Republished at once (the same second, the same size: nginx's ETag is the mtime in seconds
  // and the size, so Publish moves the new file's mtime on); nginx notices within its
  // open_file_cache_valid of 1 s.
  PublishOptions po;
  po.copy = true;
  ASSERT_TRUE(Publish(*container_, published_.manifest.parent_path(), po).ok());
  // Read until nginx has looked at the file again (within a second; 5 s at most).
  auto r = (*src)->Read(0, 96);
  int reads = 1;
  for (const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(5);
       r.ok() && std::chrono::steady_clock::now() < until; ++reads) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    r = (*src)->Read(0, 96);
  }
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(r.status().message().find("changed on the server"), std::string::npos)
      << r.status().ToString();
  // The HEAD, the first read, the reads before nginx saw the change, the refused one.
  EXPECT_EQ(Log(2 + static_cast<std::uint64_t>(reads)).by_status[412], 1u);
}

TEST_F(Served, AMissingSeaSaysWhatWasExpectedThere) {
  auto where = OpenSeaLocation(server_->url() + "/nothing");
  ASSERT_FALSE(where.ok());
  EXPECT_EQ(where.status().code(), StatusCode::kNotFound);
  EXPECT_NE(where.status().message().find("/nothing/sea.json"), std::string::npos)
      << where.status().ToString();
  EXPECT_NE(where.status().message().find("soi sea publish"), std::string::npos);
  auto bare = HttpSource::Open(server_->url() + "/grid/none.soi");
  ASSERT_FALSE(bare.ok());
  EXPECT_EQ(bare.status().code(), StatusCode::kNotFound);
}

TEST_F(Served, TheCutOverHttpIsTheCutOverTheFile) {
  prefetch::PrefetchedSeaOptions po;
  po.prefetcher.cut.budget_mb = 1;  // every image of the 30 at 64 px: one end state
  po.bytes_per_second = 0;
  auto where = OpenSeaLocation(url_);
  ASSERT_TRUE(where.ok());
  auto remote = prefetch::PrefetchedSea::Open(where->source, po);
  auto local = prefetch::PrefetchedSea::Open(*container_, po);
  ASSERT_TRUE(remote.ok() && local.ok()) << remote.status().ToString();
  const prefetch::ViewerState v{{1.25, 1.2}, {0, 0}, 0};
  for (auto* s : {remote->get(), local->get()}) {
    s->prefetcher().SetViewer(v);
    ASSERT_TRUE(s->prefetcher().WaitIdle(20));
  }
  // With room for every node the idle cut is the whole tree whatever the fetch order (HTTP
  // reads four nodes a request, the file one).
  const auto r = (*remote)->prefetcher().Resident(), l = (*local)->prefetcher().Resident();
  EXPECT_EQ(std::set<std::int32_t>(r.begin(), r.end()), std::set<std::int32_t>(l.begin(), l.end()));
  EXPECT_EQ((*remote)->prefetcher().stats().load_errors, 0u);
  EXPECT_EQ((*remote)->prefetcher().CheckInvariants(), "");
  // The decoded images are the same images.
  for (const std::int32_t n : r) {
    const auto a = (*remote)->prefetcher().Image(n), b = (*local)->prefetcher().Image(n);
    if (!a || !b) continue;
    const auto* ia = static_cast<const image::Image*>(a.get());
    const auto* ib = static_cast<const image::Image*>(b.get());
    ASSERT_EQ(ia->stride() * static_cast<std::size_t>(ia->height()),
              ib->stride() * static_cast<std::size_t>(ib->height()));
    EXPECT_EQ(
        std::memcmp(ia->data(), ib->data(), ia->stride() * static_cast<std::size_t>(ia->height())),
        0)
        << "node " << n;
  }
}

TEST_F(Served, ACorruptBlobOnTheServerLeavesTheCoarserCutAndNamesTheNode) {
  auto file = sea::SeaFile::Open(*container_);
  ASSERT_TRUE(file.ok());
  const sea::SeaDirectory& dir = (*file)->directory();
  // The deepest stored node: the cut must hold its ancestors and can keep them.
  std::int32_t deep = -1;
  for (std::size_t k = 0; k < dir.nodes().size(); ++k) {
    if (dir.nodes()[k].blob == sea::kNoNode) continue;
    if (deep < 0 || dir.nodes()[k].tree.level > dir.node(deep).tree.level)
      deep = static_cast<std::int32_t>(k);
  }
  ASSERT_GE(deep, 0);
  const sea::BlobRef& b = dir.blobs()[static_cast<std::size_t>(dir.node(deep).blob)];
  {
    std::fstream f(published_.container, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(b.offset + b.size / 2));
    f.put('\x5a');
  }
  prefetch::PrefetchedSeaOptions po;
  po.bytes_per_second = 0;
  auto where = OpenSeaLocation(url_);
  ASSERT_TRUE(where.ok()) << where.status().ToString();
  auto s = prefetch::PrefetchedSea::Open(where->source, po);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  const geom::Vec2d at = dir.node(deep).tree.position;
  (*s)->prefetcher().SetViewer({at, {0, 0}, 0});
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while ((*s)->prefetcher().stats().load_errors == 0 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  const prefetch::CutStats st = (*s)->prefetcher().stats();
  ASSERT_GT(st.load_errors, 0u);
  EXPECT_NE(st.last_error.find("node " + std::to_string(deep)), std::string::npos) << st.last_error;
  EXPECT_NE(st.last_error.find("CRC"), std::string::npos) << st.last_error;
  EXPECT_EQ((*s)->prefetcher().CheckInvariants(), "");
  const auto resident = (*s)->prefetcher().Resident();
  const std::set<std::int32_t> cached(resident.begin(), resident.end());
  EXPECT_FALSE(cached.count(deep));
  EXPECT_TRUE(cached.count(dir.node(deep).tree.parent)) << "the coarser level stays";
  // The viewer still has a triangle of images around it.
  auto locator = (*s)->prefetcher().NewLocator();
  EXPECT_TRUE((*s)->prefetcher().Acquire(at, locator.get()).surrounding().size > 0);
}

TEST(NginxConfig, EveryFieldOfTheServerBlockIsFilledIn) {
  NginxOptions o;
  o.root = "/srv/seas";
  o.prefix = "/tmp/p";
  const std::string c = NginxConfig(o, 8123);
  for (const char* field : {"@LISTEN@", "@ROOT@", "@ACCESS_LOG@"})
    EXPECT_EQ(c.find(field), std::string::npos) << field;
  EXPECT_NE(c.find("listen 127.0.0.1:8123;"), std::string::npos);
  EXPECT_NE(c.find("root /srv/seas;"), std::string::npos);
  EXPECT_NE(c.find("gzip off;"), std::string::npos);
  EXPECT_NE(c.find("max_ranges 1;"), std::string::npos);
}

// ------------------------------------------------------------------ a server misbehaving on cue

using testing::FaultyHttpServer;
using Kind = FaultyHttpServer::Kind;

std::string Content() {
  std::string s(100000, '\0');
  for (std::size_t k = 0; k < s.size(); ++k) s[k] = static_cast<char>(k * 131 % 251);
  return s;
}

HttpOptions Quick() {
  HttpOptions o;
  o.backoff_s = 0.01;
  o.retries = 2;
  o.low_speed_s = 1;
  o.timeout_s = 5;
  return o;
}

TEST(HttpFaults, TransientFailuresAreRetriedAndThenTheBytesCome) {
  const std::string content = Content();
  FaultyHttpServer server(content, [](const FaultyHttpServer::Request& r) {
    FaultyHttpServer::Reply reply;
    if (r.method == "GET" && r.number <= 2) reply.kind = Kind::kStatus;  // 503, twice
    return reply;
  });
  auto src = HttpSource::Open(server.url(), Quick());
  ASSERT_TRUE(src.ok()) << src.status().ToString();
  EXPECT_EQ((*src)->size(), content.size());
  auto r = (*src)->Read(1000, 5000);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(std::string(r->begin(), r->end()), content.substr(1000, 5000));
  EXPECT_EQ((*src)->stats().retries, 2u);
  // Every range carried the ETag the HEAD gave.
  for (const auto& req : server.log())
    if (req.method == "GET") {
      EXPECT_EQ(req.if_match, "\"test-etag\"");
    }
}

TEST(HttpFaults, AFailureThatLastsNamesUrlRangeAndAttempts) {
  FaultyHttpServer server(Content(), [](const FaultyHttpServer::Request& r) {
    FaultyHttpServer::Reply reply;
    if (r.method == "GET") reply.kind = Kind::kStatus;
    return reply;
  });
  auto src = HttpSource::Open(server.url(), Quick());
  ASSERT_TRUE(src.ok());
  auto r = (*src)->Read(10, 20);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kUnavailable);
  const std::string m = r.status().message();
  EXPECT_NE(m.find(server.url() + " bytes 10-29"), std::string::npos) << m;
  EXPECT_NE(m.find("HTTP 503"), std::string::npos) << m;
  EXPECT_NE(m.find("3 attempts"), std::string::npos) << m;
  EXPECT_EQ((*src)->stats().failures, 1u);
}

TEST(HttpFaults, TheWholeFileForARangeIsRefused) {
  FaultyHttpServer server(Content(), [](const FaultyHttpServer::Request&) {
    return FaultyHttpServer::Reply{Kind::kWholeFile};
  });
  auto src = HttpSource::Open(server.url(), Quick());
  ASSERT_TRUE(src.ok());
  auto r = (*src)->Read(10, 20);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kCorrupt);
  EXPECT_NE(r.status().message().find("with the whole file (HTTP 200)"), std::string::npos)
      << r.status().ToString();
}

TEST(HttpFaults, ABodyCutShortIsRetriedThenNamed) {
  const std::string content = Content();
  FaultyHttpServer cut_once(content, [](const FaultyHttpServer::Request& r) {
    return FaultyHttpServer::Reply{r.number == 1 ? Kind::kTruncate : Kind::kGood};
  });
  auto src = HttpSource::Open(cut_once.url(), Quick());
  ASSERT_TRUE(src.ok());
  auto r = (*src)->Read(0, 40000);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(std::string(r->begin(), r->end()), content.substr(0, 40000));
  EXPECT_EQ((*src)->stats().retries, 1u);

  FaultyHttpServer cut_always(content, [](const FaultyHttpServer::Request& q) {
    return FaultyHttpServer::Reply{q.method == "GET" ? Kind::kTruncate : Kind::kGood};
  });
  auto bad = HttpSource::Open(cut_always.url(), Quick());
  ASSERT_TRUE(bad.ok());
  auto f = (*bad)->Read(0, 40000);
  ASSERT_FALSE(f.ok());
  EXPECT_NE(f.status().message().find(cut_always.url() + " bytes 0-39999"), std::string::npos)
      << f.status().ToString();
}

TEST(HttpFaults, AStalledServerIsAbandonedWithinTheLowSpeedLimit) {
  FaultyHttpServer server(Content(), [](const FaultyHttpServer::Request& r) {
    return FaultyHttpServer::Reply{r.method == "GET" ? Kind::kStall : Kind::kGood};
  });
  HttpOptions o = Quick();
  o.retries = 1;
  auto src = HttpSource::Open(server.url(), o);
  ASSERT_TRUE(src.ok());
  auto r = (*src)->Read(0, 1000);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kUnavailable) << r.status().ToString();
  // Each attempt was abandoned by the low-speed limit (curl says so), not by the 5 s timeout nor
  // by the server's 30 s stall ending.
  EXPECT_NE(r.status().message().find("too slow"), std::string::npos) << r.status().ToString();
  EXPECT_NE(r.status().message().find("2 attempts"), std::string::npos) << r.status().ToString();
}

TEST(HttpFaults, AWrongContentRangeIsRefused) {
  FaultyHttpServer server(Content(), [](const FaultyHttpServer::Request&) {
    return FaultyHttpServer::Reply{Kind::kWrongRange};
  });
  auto src = HttpSource::Open(server.url(), Quick());
  ASSERT_TRUE(src.ok());
  auto r = (*src)->Read(500, 100);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kCorrupt);
  EXPECT_NE(r.status().message().find("Content-Range 'bytes 0-99/100000'"), std::string::npos)
      << r.status().ToString();
}

TEST(HttpFaults, AServerWithoutRangesIsRefusedAtOpen) {
  FaultyHttpServer server(Content(), [](const FaultyHttpServer::Request&) {
    return FaultyHttpServer::Reply{Kind::kNoRanges};
  });
  auto src = HttpSource::Open(server.url(), Quick());
  ASSERT_FALSE(src.ok());
  EXPECT_EQ(src.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(src.status().message().find("does not serve byte ranges"), std::string::npos);
}

TEST(HttpFaults, AGoneSeaIsNotFound) {
  FaultyHttpServer server(Content(), [](const FaultyHttpServer::Request& r) {
    FaultyHttpServer::Reply reply;
    if (r.method == "GET") {
      reply.kind = Kind::kStatus;
      reply.status = 404;
    }
    return reply;
  });
  auto src = HttpSource::Open(server.url(), Quick());
  ASSERT_TRUE(src.ok());
  auto r = (*src)->Read(0, 10);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kNotFound);
  EXPECT_NE(r.status().message().find("gone from the server"), std::string::npos);
  EXPECT_EQ(server.requests(), 2) << "a 404 is not retried";
}

TEST(Manifest, EachBrokenFieldIsNamed) {
  const std::string good =
      R"({"format":"soi-sea-publication","version":1,"container":"sea.soi","size":10})";
  EXPECT_TRUE(ParseManifest(good, "m").ok());
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"{", "not JSON"},
      {R"({"format":"x","version":1,"container":"sea.soi","size":1})", "format"},
      {R"({"format":"soi-sea-publication","version":2,"container":"sea.soi","size":1})", "version"},
      {R"({"format":"soi-sea-publication","version":1,"container":"../x.soi","size":1})",
       "container"},
      {R"({"format":"soi-sea-publication","version":1,"container":"sea.soi","size":-1})", "size"},
      {R"({"format":"soi-sea-publication","version":1,"container":"sea.soi","size":1,"scene":"a/b"})",
       "scene"}};
  for (const auto& [text, field] : cases) {
    auto m = ParseManifest(text, "pub/sea.json");
    ASSERT_FALSE(m.ok()) << text;
    EXPECT_NE(m.status().message().find("pub/sea.json: " + field), std::string::npos)
        << m.status().ToString();
  }
}

TEST(AccessLog, TheSoiSeaFormatSumsUpAndOddLinesAreCounted) {
  const std::string log =
      "1798196917.844 206 GET \"/g/sea.soi\" 10206 9760 0.001 \"bytes=0-9759\" 9 31\n"
      "1798196917.900 200 HEAD \"/g/sea.soi\" 300 0 0.000 \"-\" 9 32\n"
      "1798196918.100 412 GET \"/g/sea.soi\" 400 150 0.002 \"bytes=5-9\" 10 1\n"
      "garbage line\n";
  const AccessLogSummary s = ParseAccessLog(log);
  EXPECT_EQ(s.requests, 3u);
  EXPECT_EQ(s.ranged, 2u);
  EXPECT_EQ(s.bytes_sent, 10906u);
  EXPECT_EQ(s.body_bytes, 9910u);
  EXPECT_EQ(s.by_status.at(206), 1u);
  EXPECT_EQ(s.connections, 2u);
  EXPECT_EQ(s.malformed, 1u);
  EXPECT_NEAR(s.last_s - s.first_s, 0.256, 1e-6);
  EXPECT_NEAR(s.request_time_max_s, 0.002, 1e-9);
}

}  // namespace
}  // namespace soi::serve
