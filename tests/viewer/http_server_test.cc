#include "services/viewer/http_server.h"

#include <gtest/gtest.h>

#include <atomic>
#include <condition_variable>
#include <cstdlib>
#include <mutex>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <thread>
#include <vector>

#include "tests/viewer/http_test_client.h"

namespace msact::viewer {
namespace {

using nlohmann::json;

// A server with routes that echo the request, answer a fixed status, throw, and meet another
// request inside the handler; every call is counted.
class HttpServerTest : public ::testing::Test {
 protected:
  HttpServerTest()
      : dut_("127.0.0.1:0", 2,
             {{"/echo",
               [this](const HttpRequest& r) {
                 ++calls_;
                 return HttpResponse::Json(json{{"method", r.method},
                                                {"path", r.path},
                                                {"query", r.query},
                                                {"headers", r.headers},
                                                {"body_size", r.body.size()},
                                                {"body_start", r.body.substr(0, 16)}});
               }},
              {"/status",
               [](const HttpRequest&) {
                 return HttpResponse{422, "text/plain", "x"};
               }},
              {"/latin1",
               [](const HttpRequest&) {
                 return HttpResponse::Json(json{{"name", "caf\xE9"}});
               }},
              {"/throw",
               [](const HttpRequest&) -> HttpResponse { throw std::runtime_error("boom"); }},
              {"/throw-int", [](const HttpRequest&) -> HttpResponse { throw 7; }},
              {"/meet", [this](const HttpRequest&) { return Meet(); }}}) {}

  testing::HttpResult Get(const std::string& path) {
    return testing::HttpRequest(dut_.port(), "GET", path);
  }
  json Echo(const std::string& method, const std::string& path, const std::string& body = "",
            const std::string& headers = "") {
    const testing::HttpResult r = testing::HttpRequest(dut_.port(), method, path, body, headers);
    EXPECT_EQ(r.status, 200) << method << " " << path << ": " << r.body;
    return json::parse(r.body, nullptr, false);
  }
  static std::string Error(const testing::HttpResult& r) {
    const json body = json::parse(r.body, nullptr, false);
    return body.is_object() && body.contains("error") ? body["error"].get<std::string>() : r.body;
  }
  // Waits (up to 10 s) until two requests are inside this handler at once.
  HttpResponse Meet() {
    std::unique_lock<std::mutex> lock(mutex_);
    ++inside_;
    met_.notify_all();
    const bool together =
        met_.wait_for(lock, std::chrono::seconds(10), [&] { return inside_ >= 2; });
    return HttpResponse::Json(together ? "together" : "alone");
  }

  std::atomic<int> calls_{0};
  std::mutex mutex_;
  std::condition_variable met_;
  int inside_ = 0;
  HttpServer dut_;
};

TEST_F(HttpServerTest, ExactPathsReachTheirHandlerWhoseAnswerIsSentAsIs) {
  const testing::HttpResult status = Get("/status");
  EXPECT_EQ(status.status, 422);
  EXPECT_EQ(status.content_type, "text/plain");
  EXPECT_EQ(status.body, "x");
  const testing::HttpResult echo = Get("/echo");
  EXPECT_EQ(echo.status, 200);
  EXPECT_EQ(echo.content_type, "application/json");
  for (const char* path : {"/echo/", "/ech", "/echo/x", "/", "/nothing"}) {
    const testing::HttpResult r = Get(path);
    EXPECT_EQ(r.status, 404) << path;
    EXPECT_EQ(Error(r), std::string("no such page: ") + path);
  }
  EXPECT_EQ(calls_, 1);
}

// civetweb URL-decodes the path: "%FF" reaches the server as a byte that is no UTF-8, and so
// can a handler's text, from a heartbeat or an episode file.
TEST_F(HttpServerTest, BytesThatAreNoUtf8AreAnsweredWithReplacementCharacters) {
  const testing::HttpResult missing = Get("/%FF%FE");
  EXPECT_EQ(missing.status, 404);
  EXPECT_EQ(Error(missing), "no such page: /\uFFFD\uFFFD");
  const testing::HttpResult latin1 = Get("/latin1");
  EXPECT_EQ(latin1.status, 200);
  EXPECT_EQ(json::parse(latin1.body)["name"], "caf\uFFFD");
  EXPECT_EQ(Get("/status").status, 422) << "the server goes on";
}

TEST_F(HttpServerTest, OnlyGetAndPostAreServed) {
  for (const char* method : {"PUT", "DELETE", "PATCH", "OPTIONS"}) {
    const testing::HttpResult r = testing::HttpRequest(dut_.port(), method, "/echo", "{}");
    EXPECT_EQ(r.status, 405) << method;
    EXPECT_EQ(Error(r), std::string(method) + " is not served: GET or POST");
  }
  EXPECT_EQ(calls_, 0) << "no handler saw them";
  const json posted = Echo("POST", "/echo", "{\"a\": 1}");
  EXPECT_EQ(posted["method"], "POST");
  EXPECT_EQ(posted["body_start"], "{\"a\": 1}");
}

TEST_F(HttpServerTest, TheQueryIsSplitAndUrlDecodedAndLeftOutOfThePath) {
  const json r = Echo("GET", "/echo?name=a%20b&plus=1+2&empty=&flag&dup=1&dup=2&%6Bey=%2F..%2Fx");
  EXPECT_EQ(r["path"], "/echo");
  EXPECT_EQ(r["query"], json({{"name", "a b"},
                              {"plus", "1 2"},
                              {"empty", ""},
                              {"flag", ""},
                              {"dup", "2"},
                              {"key", "/../x"}}));
  EXPECT_EQ(Echo("GET", "/echo")["query"], json::object());
}

TEST_F(HttpServerTest, HandlersSeeOnlyTheListedHeadersUnderLowerCaseNames) {
  const json r =
      Echo("POST", "/echo", "", "X-Msact-Control: yes\r\nContent-Type: text/x\r\nX-Other: 1\r\n");
  EXPECT_EQ(r["headers"], json({{"content-type", "text/x"}, {"x-msact-control", "yes"}}));
}

TEST_F(HttpServerTest, BodiesUpTo64KiBAreReadWholeLargerOnesRefusedUnread) {
  EXPECT_EQ(Echo("POST", "/echo", std::string(64 * 1024, 'a'))["body_size"], 64 * 1024);
  const testing::HttpResult over =
      testing::HttpRequest(dut_.port(), "POST", "/echo", std::string(64 * 1024 + 1, 'a'));
  EXPECT_EQ(over.status, 413);
  EXPECT_EQ(Error(over), "request body over 64 KiB");
  EXPECT_EQ(calls_, 1);
}

// A chunked body declares no length: the limit holds while it is read.
TEST_F(HttpServerTest, AChunkedBodyIsReadUpToTheLimitToo) {
  const auto chunked = [](int chunks) {
    std::string request =
        "POST /echo HTTP/1.1\r\nHost: 127.0.0.1\r\nTransfer-Encoding: chunked\r\n"
        "Connection: close\r\n\r\n";
    for (int i = 0; i < chunks; ++i) request += "2000\r\n" + std::string(0x2000, 'c') + "\r\n";
    return request + "0\r\n\r\n";
  };
  const std::string small = testing::RawHttpExchange(dut_.port(), chunked(2));
  EXPECT_EQ(small.rfind("HTTP/1.1 200 OK\r\n", 0), 0u) << small.substr(0, 200);
  EXPECT_NE(small.find("\"body_size\":16384"), std::string::npos) << small.substr(0, 400);
  const std::string large = testing::RawHttpExchange(dut_.port(), chunked(9));  // 72 KiB
  EXPECT_EQ(large.rfind("HTTP/1.1 413 Payload Too Large\r\n", 0), 0u) << large.substr(0, 200);
  EXPECT_EQ(calls_, 1);
}

TEST_F(HttpServerTest, AThrowingHandlerAnswers500WithItsMessageAndTheServerGoesOn) {
  const testing::HttpResult thrown = Get("/throw");
  EXPECT_EQ(thrown.status, 500);
  EXPECT_EQ(Error(thrown), "boom");
  const testing::HttpResult unknown = Get("/throw-int");
  EXPECT_EQ(unknown.status, 500);
  EXPECT_EQ(Error(unknown), "unknown error");
  EXPECT_EQ(Get("/echo").status, 200);
}

TEST_F(HttpServerTest, ResponsesCarryTheirLengthAndForbidCachingAndSniffing) {
  const std::string response = testing::RawHttpExchange(
      dut_.port(), "GET /status HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n");
  EXPECT_EQ(response.rfind("HTTP/1.1 422 Unprocessable Entity\r\n", 0), 0u) << response;
  for (const char* header :
       {"Content-Type: text/plain\r\n", "Content-Length: 1\r\n", "Cache-Control: no-store\r\n",
        "X-Content-Type-Options: nosniff\r\n", "Connection: close\r\n"}) {
    EXPECT_NE(response.find(header), std::string::npos) << header << " in " << response;
  }
  EXPECT_EQ(response.substr(response.size() - 5), "\r\n\r\nx");
}

// The server maps paths to handlers and nothing else: no path, however it climbs, reaches a
// file, and dot segments are resolved before the route is looked up.
TEST_F(HttpServerTest, PathsThatClimbReachNoFileOnlyTheRoutes) {
  for (const char* path : {"/../../../../etc/passwd", "/echo/../../etc/passwd",
                           "/%2e%2e/etc/passwd", "/..%2f..%2fetc%2fpasswd"}) {
    const std::string response = testing::RawHttpExchange(
        dut_.port(), std::string("GET ") + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
    EXPECT_TRUE(response.rfind("HTTP/1.1 404 ", 0) == 0 || response.rfind("HTTP/1.1 400 ", 0) == 0)
        << path << ": " << response.substr(0, 200);
    EXPECT_EQ(response.find("root:"), std::string::npos) << path;
  }
  EXPECT_EQ(Echo("GET", "/status/../echo")["path"], "/echo");
}

TEST_F(HttpServerTest, AMalformedRequestGetsAnErrorAndTheServerGoesOn) {
  const std::vector<std::string> requests = {
      "NONSENSE\r\n\r\n", "GET\r\n\r\n", "GET /echo HTTP/9.9\r\n\r\n",
      "GET /echo HTTP/1.1\r\nContent-Length: -5\r\n\r\n", std::string(10000, 'G') + "\r\n\r\n"};
  for (const std::string& request : requests) {
    const std::string response = testing::RawHttpExchange(dut_.port(), request);
    // civetweb answers these itself (400, 505, ...) or closes the connection.
    const size_t space = response.find(' ');
    const int status = space == std::string::npos ? 0 : std::atoi(response.c_str() + space + 1);
    EXPECT_TRUE(response.empty() || status >= 400)
        << request.substr(0, 40) << " -> " << response.substr(0, 200);
  }
  EXPECT_EQ(calls_, 0);
  EXPECT_EQ(Get("/echo").status, 200);
}

TEST_F(HttpServerTest, HandlersRunConcurrentlyOnTheWorkerThreads) {
  testing::HttpResult first, second;
  std::thread a([&] { first = Get("/meet"); });
  std::thread b([&] { second = Get("/meet"); });
  a.join();
  b.join();
  EXPECT_EQ(first.body, "\"together\"");
  EXPECT_EQ(second.body, "\"together\"");
}

TEST(HttpServerListenTest, PortZeroPicksAFreePortAndATakenOrMalformedAddressIsAnError) {
  const HttpServer a("127.0.0.1:0", 1, {});
  const HttpServer b("127.0.0.1:0", 1, {});
  EXPECT_GT(a.port(), 0);
  EXPECT_GT(b.port(), 0);
  EXPECT_NE(a.port(), b.port());
  const std::string taken = "127.0.0.1:" + std::to_string(a.port());
  try {
    HttpServer c(taken, 1, {});
    FAIL() << "two servers on " << taken;
  } catch (const HttpError& error) {
    EXPECT_NE(std::string(error.what()).find("cannot listen on " + taken), std::string::npos)
        << error.what();
  }
  EXPECT_THROW(HttpServer("not an address", 1, {}), HttpError);
  EXPECT_EQ(testing::HttpRequest(a.port(), "GET", "/").status, 404) << "a still serves";
}

}  // namespace
}  // namespace msact::viewer
