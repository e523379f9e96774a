#include "egowam/serve/client.h"

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

namespace egowam::serve {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;

struct Url {
  std::string host, port, path;
};

Url parse_url(const std::string& url) {
  const std::string scheme = "ws://";
  check(url.rfind(scheme, 0) == 0, "serve client: '", url, "' is not a ws://HOST:PORT url");
  std::string rest = url.substr(scheme.size());
  Url u;
  const size_t slash = rest.find('/');
  u.path = slash == std::string::npos ? "/" : rest.substr(slash);
  rest = rest.substr(0, slash);
  const size_t colon = rest.rfind(':');
  check(colon != std::string::npos && colon > 0 && colon + 1 < rest.size(), "serve client: '", url,
        "' has no HOST:PORT");
  u.host = rest.substr(0, colon);
  u.port = rest.substr(colon + 1);
  return u;
}

}  // namespace

struct Client::Impl {
  std::string url;
  asio::io_context ioc;
  websocket::stream<tcp::socket> ws{ioc};
  std::string metadata_message;
  ModelSpec metadata;
  beast::flat_buffer buffer;
};

Client::Client(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Client::Client(Client&&) noexcept = default;
Client& Client::operator=(Client&&) noexcept = default;
Client::~Client() {
  if (impl_) close();
}

Client Client::connect(const std::string& url, const std::string& api_key) {
  auto impl = std::make_unique<Impl>();
  impl->url = url;
  const Url u = parse_url(url);
  try {
    tcp::resolver resolver(impl->ioc);
    asio::connect(impl->ws.next_layer(), resolver.resolve(u.host, u.port));
    impl->ws.next_layer().set_option(tcp::no_delay(true));
    impl->ws.read_message_max(0);
    impl->ws.set_option(websocket::stream_base::decorator([api_key](websocket::request_type& req) {
      req.set(http::field::user_agent, "egowam");
      if (!api_key.empty()) req.set(http::field::authorization, "Api-Key " + api_key);
    }));
    impl->ws.handshake(u.host + ":" + u.port, u.path);
    impl->ws.read(impl->buffer);
    impl->metadata_message = beast::buffers_to_string(impl->buffer.data());
    impl->buffer.clear();
  } catch (const beast::system_error& e) {
    fail("serve client: ", url, ": ", e.code().message());
  }
  impl->metadata = parse_metadata(impl->metadata_message);
  return Client(std::move(impl));
}

const std::string& Client::metadata_message() const { return impl_->metadata_message; }
const ModelSpec& Client::metadata() const { return impl_->metadata; }

std::string Client::request(std::string_view message, bool* text) {
  auto& s = *impl_;
  try {
    s.ws.binary(true);
    s.ws.write(asio::buffer(message.data(), message.size()));
    s.buffer.clear();
    s.ws.read(s.buffer);
  } catch (const beast::system_error& e) {
    fail("serve client: ", s.url, ": ", e.code().message());
  }
  if (text) *text = s.ws.got_text();
  std::string reply = beast::buffers_to_string(s.buffer.data());
  s.buffer.clear();
  return reply;
}

policy::ActionChunk Client::act(const policy::Observation& observation, std::optional<uint64_t> noise_seed,
                                ServerTiming* timing) {
  bool text = false;
  const std::string reply = request(request_message(observation, noise_seed), &text);
  check(!text, impl_->url, ": ", reply);
  return parse_action_reply(reply, timing);
}

void Client::close() {
  beast::error_code ec;
  if (impl_->ws.is_open()) impl_->ws.close(websocket::close_code::normal, ec);
}

}  // namespace egowam::serve
