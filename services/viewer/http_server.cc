#include "services/viewer/http_server.h"

#include <civetweb.h>

#include <cctype>
#include <cstring>
#include <mutex>

#include <nlohmann/json.hpp>

namespace msact::viewer {
namespace {

constexpr size_t kMaxBodyBytes = 64 * 1024;

std::string Decode(const std::string& text) {
  std::string out(text.size() + 1, '\0');
  const int n = mg_url_decode(text.c_str(), static_cast<int>(text.size()), out.data(),
                              static_cast<int>(out.size()), /*is_form_url_encoded=*/1);
  out.resize(n < 0 ? 0 : static_cast<size_t>(n));
  return out;
}

std::map<std::string, std::string> ParseQuery(const char* query) {
  std::map<std::string, std::string> out;
  if (query == nullptr) return out;
  const std::string text(query);
  size_t begin = 0;
  while (begin <= text.size()) {
    size_t end = text.find('&', begin);
    if (end == std::string::npos) end = text.size();
    const std::string pair = text.substr(begin, end - begin);
    const size_t eq = pair.find('=');
    if (!pair.empty()) {
      out[Decode(pair.substr(0, eq))] = eq == std::string::npos ? "" : Decode(pair.substr(eq + 1));
    }
    begin = end + 1;
  }
  return out;
}

const char* ReasonPhrase(int status) {
  switch (status) {
    case 200:
      return "OK";
    case 202:
      return "Accepted";
    case 400:
      return "Bad Request";
    case 403:
      return "Forbidden";
    case 404:
      return "Not Found";
    case 405:
      return "Method Not Allowed";
    case 409:
      return "Conflict";
    case 413:
      return "Payload Too Large";
    case 422:
      return "Unprocessable Entity";
    default:
      return status >= 500 ? "Internal Server Error" : "Status";
  }
}

void Send(mg_connection* connection, const HttpResponse& response) {
  mg_printf(connection,
            "HTTP/1.1 %d %s\r\nContent-Type: %s\r\nContent-Length: %zu\r\n"
            "Cache-Control: no-store\r\nX-Content-Type-Options: nosniff\r\n"
            "Connection: close\r\n\r\n",
            response.status, ReasonPhrase(response.status), response.content_type.c_str(),
            response.body.size());
  mg_write(connection, response.body.data(), response.body.size());
}

}  // namespace

HttpResponse HttpResponse::Json(const nlohmann::json& value, int status) {
  return {status, "application/json",
          value.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace)};
}

HttpResponse HttpResponse::Error(int status, const std::string& message) {
  return Json(nlohmann::json{{"error", message}}, status);
}

HttpServer::HttpServer(const std::string& listen, int num_threads,
                       std::vector<std::pair<std::string, HttpHandler>> routes) {
  for (auto& [path, handler] : routes) routes_[path] = std::move(handler);
  static std::once_flag library_once;
  std::call_once(library_once, [] { mg_init_library(0); });
  const std::string threads = std::to_string(num_threads);
  const char* options[] = {"listening_ports",    listen.c_str(), "num_threads", threads.c_str(),
                           "request_timeout_ms", "10000",        nullptr};
  mg_callbacks callbacks{};
  // civetweb prints its own errors to stderr otherwise; the exception says what failed.
  callbacks.log_message = [](const mg_connection*, const char*) { return 1; };
  context_ = mg_start(&callbacks, nullptr, options);
  if (context_ == nullptr) {
    throw HttpError("cannot listen on " + listen +
                    " (address in use, or not HOST:PORT with a local address)");
  }
  mg_set_request_handler(context_, "/", &HttpServer::OnRequest, this);
  mg_server_port ports[4];
  const int num_ports = mg_get_server_ports(context_, 4, ports);
  port_ = num_ports > 0 ? ports[0].port : 0;
}

HttpServer::~HttpServer() {
  if (context_ != nullptr) mg_stop(context_);
}

HttpResponse HttpServer::Dispatch(const HttpRequest& request) const {
  try {
    if (request.method != "GET" && request.method != "POST") {
      return HttpResponse::Error(405, request.method + " is not served: GET or POST");
    }
    const auto it = routes_.find(request.path);
    if (it == routes_.end()) return HttpResponse::Error(404, "no such page: " + request.path);
    return it->second(request);
  } catch (const std::exception& error) {
    return HttpResponse::Error(500, error.what());
  } catch (...) {
    return HttpResponse::Error(500, "unknown error");
  }
}

int HttpServer::OnRequest(mg_connection* connection, void* self) {
  const mg_request_info* info = mg_get_request_info(connection);
  HttpRequest request;
  request.method = info->request_method != nullptr ? info->request_method : "";
  request.path = info->local_uri != nullptr ? info->local_uri : "/";
  request.query = ParseQuery(info->query_string);
  for (const std::string& name : kHeaders) {
    if (const char* value = mg_get_header(connection, name.c_str())) request.headers[name] = value;
  }
  HttpResponse response;
  if (info->content_length > static_cast<long long>(kMaxBodyBytes)) {
    response = HttpResponse::Error(413, "request body over 64 KiB");
  } else {
    char buffer[4096];
    int n = 0;
    while (request.body.size() <= kMaxBodyBytes &&
           (n = mg_read(connection, buffer, sizeof(buffer))) > 0) {
      request.body.append(buffer, static_cast<size_t>(n));
    }
    response = request.body.size() > kMaxBodyBytes
                   ? HttpResponse::Error(413, "request body over 64 KiB")
                   : static_cast<const HttpServer*>(self)->Dispatch(request);
  }
  Send(connection, response);
  return response.status;
}

}  // namespace msact::viewer
