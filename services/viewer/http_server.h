#pragma once

#include <functional>
#include <map>
#include <nlohmann/json_fwd.hpp>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

struct mg_context;
struct mg_connection;

namespace msact::viewer {

/// Thrown when the server cannot listen (address in use, malformed --listen).
class HttpError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One request as a handler sees it. Query parameters are URL-decoded.
struct HttpRequest {
  std::string method;  ///< "GET", "POST", ...
  std::string path;    ///< without the query string
  std::map<std::string, std::string> query;
  std::map<std::string, std::string> headers;  ///< names lower-case; only those asked for
  std::string body;
};

/// What a handler answers.
struct HttpResponse {
  int status = 200;
  std::string content_type = "application/json";
  std::string body;

  /// `value` as JSON text. A string in it that is not UTF-8 (a byte from a URL, a heartbeat, an
  /// episode's task: anyone's) is sent with U+FFFD for each bad byte instead of failing.
  static HttpResponse Json(const nlohmann::json& value, int status = 200);
  static HttpResponse Error(int status, const std::string& message);  ///< {"error": message}
};

using HttpHandler = std::function<HttpResponse(const HttpRequest&)>;

/// A small HTTP/1.1 server (civetweb) that routes exact paths to handlers, for the viewer.
/// Handlers run on the server's worker threads, concurrently: what they touch must be
/// thread-safe. A handler that throws answers 500 with the message; nothing escapes into
/// civetweb. Only GET and POST are served (else 405); request bodies above 64 KiB are refused
/// (413).
class HttpServer {
 public:
  /// Every request header a handler may read (lower-case).
  static inline const std::vector<std::string> kHeaders = {"content-type", "x-msact-control"};

  /// Listens on `listen` ("HOST:PORT"; port 0 picks a free one) with `num_threads` workers.
  /// @throws HttpError.
  HttpServer(const std::string& listen, int num_threads,
             std::vector<std::pair<std::string, HttpHandler>> routes);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  /// The port actually bound.
  int port() const { return port_; }

 private:
  static int OnRequest(mg_connection* connection, void* self);
  HttpResponse Dispatch(const HttpRequest& request) const;

  std::map<std::string, HttpHandler> routes_;
  mg_context* context_ = nullptr;
  int port_ = 0;
};

}  // namespace msact::viewer
