#include "tests/viewer/http_test_client.h"

#include <arpa/inet.h>
#include <civetweb.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <chrono>

namespace msact::testing {

HttpResult HttpRequest(int port, const std::string& method, const std::string& path,
                       const std::string& body, const std::string& extra_headers) {
  mg_init_library(0);
  char error[256] = "";
  mg_connection* connection = mg_connect_client("127.0.0.1", port, 0, error, sizeof(error));
  HttpResult result;
  if (connection == nullptr) return result;
  mg_printf(
      connection,
      "%s %s HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: %zu\r\n%sConnection: close\r\n\r\n",
      method.c_str(), path.c_str(), body.size(), extra_headers.c_str());
  mg_write(connection, body.data(), body.size());
  if (mg_get_response(connection, error, sizeof(error), 10000) >= 0) {
    const mg_response_info* info = mg_get_response_info(connection);
    result.status = info->status_code;
    for (int i = 0; i < info->num_headers; ++i) {
      if (mg_strcasecmp(info->http_headers[i].name, "Content-Type") == 0) {
        result.content_type = info->http_headers[i].value;
      }
    }
    char buffer[8192];
    int n = 0;
    while ((n = mg_read(connection, buffer, sizeof(buffer))) > 0) result.body.append(buffer, n);
  }
  mg_close_connection(connection);
  return result;
}

std::string RawHttpExchange(int port, const std::string& request) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return "";
  timeval timeout{10, 0};  // a server that never answers fails the test, never hangs it
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof(timeout));
  setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &timeout, sizeof(timeout));
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<uint16_t>(port));
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  std::string response;
  if (connect(fd, reinterpret_cast<const sockaddr*>(&address), sizeof(address)) == 0) {
    for (size_t sent = 0; sent < request.size();) {
      const ssize_t n = send(fd, request.data() + sent, request.size() - sent, MSG_NOSIGNAL);
      if (n <= 0) break;  // the server may answer (and close) before reading everything
      sent += static_cast<size_t>(n);
    }
    char buffer[8192];
    ssize_t n = 0;
    while ((n = recv(fd, buffer, sizeof(buffer), 0)) > 0) {
      response.append(buffer, static_cast<size_t>(n));
    }
  }
  close(fd);
  return response;
}

WebSocketClient::WebSocketClient(int port, const std::string& path) {
  mg_init_library(0);
  char error[256] = "";
  connection_ =
      mg_connect_websocket_client("127.0.0.1", port, 0, error, sizeof(error), path.c_str(), nullptr,
                                  &WebSocketClient::OnData, nullptr, this);
}

WebSocketClient::~WebSocketClient() {
  if (connection_ != nullptr) mg_close_connection(connection_);
}

bool WebSocketClient::Send(const std::string& text) {
  return mg_websocket_client_write(connection_, MG_WEBSOCKET_OPCODE_TEXT, text.data(),
                                   text.size()) > 0;
}

std::string WebSocketClient::Receive(int timeout_ms) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (!arrived_.wait_for(lock, std::chrono::milliseconds(timeout_ms),
                         [&] { return !messages_.empty(); })) {
    return "";
  }
  std::string message = std::move(messages_.front());
  messages_.pop_front();
  return message;
}

int WebSocketClient::OnData(mg_connection*, int flags, char* data, size_t size, void* self) {
  auto* client = static_cast<WebSocketClient*>(self);
  const int opcode = flags & 0x0f;
  if (opcode == MG_WEBSOCKET_OPCODE_CONNECTION_CLOSE) return 0;
  std::lock_guard<std::mutex> lock(client->mutex_);
  if (opcode == MG_WEBSOCKET_OPCODE_TEXT || opcode == MG_WEBSOCKET_OPCODE_CONTINUATION) {
    client->partial_.append(data, size);
  }
  if ((flags & 0x80) != 0 && !client->partial_.empty()) {  // FIN
    client->messages_.push_back(std::move(client->partial_));
    client->partial_.clear();
    client->arrived_.notify_one();
  }
  return 1;
}

}  // namespace msact::testing
