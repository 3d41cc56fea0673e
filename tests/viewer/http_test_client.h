#pragma once

// HTTP and WebSocket clients for the viewer's tests (civetweb's client API): plain requests to
// the viewer, and the Chrome DevTools Protocol to drive a headless browser.

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <string>

struct mg_connection;

namespace msact::testing {

struct HttpResult {
  int status = 0;  ///< 0 when the connection failed
  std::string content_type;
  std::string body;
};

/// One request to 127.0.0.1:`port`; `extra_headers` are whole "Name: value\r\n" lines.
HttpResult HttpRequest(int port, const std::string& method, const std::string& path,
                       const std::string& body = "", const std::string& extra_headers = "");

/// Sends `request` as given (request line, headers and body, bytes as they are) to
/// 127.0.0.1:`port` and returns everything the server sent until it closed the connection
/// (empty when it could not connect), for requests HttpRequest cannot make.
std::string RawHttpExchange(int port, const std::string& request);

/// A WebSocket client connection (text frames), with received messages queued.
class WebSocketClient {
 public:
  /// Connects to ws://127.0.0.1:`port``path`; check connected().
  WebSocketClient(int port, const std::string& path);
  ~WebSocketClient();
  bool connected() const { return connection_ != nullptr; }
  bool Send(const std::string& text);
  /// The next message, waiting up to `timeout_ms`; empty on timeout.
  std::string Receive(int timeout_ms);

 private:
  static int OnData(mg_connection* connection, int flags, char* data, size_t size, void* self);

  mg_connection* connection_ = nullptr;
  std::mutex mutex_;
  std::condition_variable arrived_;
  std::deque<std::string> messages_;
  std::string partial_;
};

}  // namespace msact::testing
