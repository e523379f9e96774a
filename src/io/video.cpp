// io/video.h through libavformat / libavcodec / libswscale.
#include "egowam/io/video.h"

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/imgutils.h>
#include <libavutil/opt.h>
#include <libswscale/swscale.h>
}

#include <algorithm>
#include <cmath>
#include <numeric>
#include <optional>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"

namespace egowam::io::video {
namespace {

std::string av_error(int code) {
  char buffer[AV_ERROR_MAX_STRING_SIZE] = {0};
  av_strerror(code, buffer, sizeof(buffer));
  return buffer;
}

struct PacketDeleter {
  void operator()(AVPacket* p) const { av_packet_free(&p); }
};
struct FrameDeleter {
  void operator()(AVFrame* f) const { av_frame_free(&f); }
};
using Packet = std::unique_ptr<AVPacket, PacketDeleter>;
using AvFrame = std::unique_ptr<AVFrame, FrameDeleter>;

}  // namespace

struct Reader::Impl {
  std::string path;
  AVFormatContext* format = nullptr;
  AVCodecContext* codec = nullptr;
  SwsContext* sws = nullptr;
  int stream = -1;
  AVRational time_base{1, 1};
  int64_t start_pts = 0;
  double fps = 0, frame_s = 0;
  bool flushed = false, eof = false;
  std::optional<Frame> pending;  // decoded, not yet consumed
  std::optional<Frame> last;     // the latest frame consumed since the last seek

  ~Impl() {
    sws_freeContext(sws);
    avcodec_free_context(&codec);
    avformat_close_input(&format);
  }

  Frame convert(const AVFrame* f) {
    sws = sws_getCachedContext(sws, f->width, f->height, static_cast<AVPixelFormat>(f->format), f->width, f->height,
                               AV_PIX_FMT_RGB24, SWS_BILINEAR, nullptr, nullptr, nullptr);
    check(sws != nullptr, path, ": cannot convert frame format (AVPixelFormat ", f->format, ") to RGB");
    Frame out;
    out.width = f->width;
    out.height = f->height;
    out.rgb.resize(static_cast<size_t>(f->width) * static_cast<size_t>(f->height) * 3);
    uint8_t* dst[1] = {out.rgb.data()};
    int stride[1] = {3 * f->width};
    sws_scale(sws, f->data, f->linesize, 0, f->height, dst, stride);
    int64_t pts = f->best_effort_timestamp != AV_NOPTS_VALUE ? f->best_effort_timestamp : f->pts;
    check(pts != AV_NOPTS_VALUE, path, ": a decoded frame has no timestamp");
    out.time_s = static_cast<double>(pts - start_pts) * av_q2d(time_base);
    return out;
  }

  // The next decoded frame in presentation order, or none at the end of the stream.
  std::optional<Frame> next() {
    if (pending) return std::exchange(pending, std::nullopt);
    AvFrame frame(av_frame_alloc());
    Packet packet(av_packet_alloc());
    while (true) {
      const int rc = avcodec_receive_frame(codec, frame.get());
      if (rc == 0) return convert(frame.get());
      if (rc == AVERROR_EOF) {
        eof = true;
        return std::nullopt;
      }
      check(rc == AVERROR(EAGAIN), path, ": decoding failed: ", av_error(rc));
      if (flushed) return std::nullopt;
      const int read = av_read_frame(format, packet.get());
      if (read == AVERROR_EOF) {
        avcodec_send_packet(codec, nullptr);  // drain the decoder
        flushed = true;
        continue;
      }
      check(read >= 0, path, ": cannot read a packet: ", av_error(read));
      if (packet->stream_index == stream) {
        const int sent = avcodec_send_packet(codec, packet.get());
        check(sent >= 0 || sent == AVERROR(EAGAIN), path, ": undecodable packet: ", av_error(sent));
      }
      av_packet_unref(packet.get());
    }
  }

  void seek(double t) {
    const double target = std::max(0.0, t - 0.5 * frame_s);
    const int64_t ts = start_pts + static_cast<int64_t>(std::floor(target / av_q2d(time_base)));
    const int rc = av_seek_frame(format, stream, ts, AVSEEK_FLAG_BACKWARD);
    check(rc >= 0, path, ": cannot seek to ", t, " s: ", av_error(rc));
    avcodec_flush_buffers(codec);
    flushed = eof = false;
    pending.reset();
    last.reset();
  }
};

Reader::Reader(const std::string& path) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.path = path;
  check(fs::exists(path), path, ": video not found");
  int rc = avformat_open_input(&m.format, path.c_str(), nullptr, nullptr);
  check(rc >= 0, path, ": cannot open video: ", av_error(rc));
  rc = avformat_find_stream_info(m.format, nullptr);
  check(rc >= 0, path, ": cannot read stream info: ", av_error(rc));
  const AVCodec* decoder = nullptr;
  m.stream = av_find_best_stream(m.format, AVMEDIA_TYPE_VIDEO, -1, -1, &decoder, 0);
  check(m.stream >= 0 && decoder != nullptr, path, ": no decodable video stream");
  AVStream* s = m.format->streams[m.stream];
  m.codec = avcodec_alloc_context3(decoder);
  check(m.codec != nullptr && avcodec_parameters_to_context(m.codec, s->codecpar) >= 0, path,
        ": cannot set up the decoder");
  m.codec->thread_count = 1;
  rc = avcodec_open2(m.codec, decoder, nullptr);
  check(rc >= 0, path, ": cannot open the ", decoder->name, " decoder: ", av_error(rc));
  m.time_base = s->time_base;
  m.start_pts = s->start_time != AV_NOPTS_VALUE ? s->start_time : 0;
  const AVRational rate = s->avg_frame_rate.num > 0 ? s->avg_frame_rate : s->r_frame_rate;
  m.fps = rate.num > 0 && rate.den > 0 ? av_q2d(rate) : 0;
  check(m.fps > 0, path, ": the video stream has no frame rate");
  m.frame_s = 1.0 / m.fps;
}

Reader::~Reader() = default;
Reader::Reader(Reader&&) noexcept = default;
Reader& Reader::operator=(Reader&&) noexcept = default;

const std::string& Reader::path() const { return impl_->path; }
int Reader::width() const { return impl_->codec->width; }
int Reader::height() const { return impl_->codec->height; }
double Reader::fps() const { return impl_->fps; }
double Reader::duration_s() const {
  return impl_->format->duration > 0 ? static_cast<double>(impl_->format->duration) / AV_TIME_BASE : 0.0;
}
std::string Reader::codec() const { return avcodec_get_name(impl_->codec->codec_id); }

std::vector<Frame> Reader::frames_at(const std::vector<double>& times_s, double tolerance_s) {
  Impl& m = *impl_;
  std::vector<size_t> order(times_s.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return times_s[a] < times_s[b]; });
  std::vector<Frame> out(times_s.size());
  for (size_t i : order) {
    const double t = times_s[i];
    check(std::isfinite(t) && t >= -tolerance_s, m.path, ": frame time ", t, " s is not a time in the video");
    const double want = t + tolerance_s;
    // Decode forward from where we are when the wanted time is just ahead; seek otherwise.
    const bool behind = m.last && m.last->time_s > want;
    const bool far = !m.last || want - m.last->time_s > 2.0;
    if (behind || far) {
      m.seek(t);
      // A seek can land on a keyframe after the time (unusual indexes): restart from the beginning.
      auto first = m.next();
      check(first.has_value(), m.path, ": no frame at or after ", t, " s (the video ends before)");
      if (first->time_s > want && t > 0) {
        m.seek(0);
        first = m.next();
        check(first.has_value(), m.path, ": the video has no frames");
      }
      check(first->time_s <= want, m.path, ": frame time ", t, " s is before the first frame (", first->time_s, " s)");
      m.last = std::move(first);
    }
    while (true) {
      auto f = m.next();
      if (!f) break;
      if (f->time_s > want) {
        m.pending = std::move(f);
        break;
      }
      m.last = std::move(f);
    }
    check(m.last.has_value(), m.path, ": no frame at ", t, " s");
    // Past the end: only within one frame interval of the last frame.
    check(m.pending || t <= m.last->time_s + m.frame_s + tolerance_s, m.path, ": frame time ", t,
          " s is past the last frame (", m.last->time_s, " s)");
    out[i] = *m.last;
  }
  return out;
}

std::vector<Frame> Reader::all_frames() {
  Impl& m = *impl_;
  m.seek(0);
  std::vector<Frame> out;
  while (auto f = m.next()) out.push_back(std::move(*f));
  m.last.reset();
  return out;
}

struct Writer::Impl {
  std::unique_ptr<fs::AtomicPath> out;
  std::string path, encoder;
  AVFormatContext* format = nullptr;
  AVCodecContext* codec = nullptr;
  AVStream* stream = nullptr;
  SwsContext* sws = nullptr;
  AvFrame frame;
  int width = 0, height = 0;
  int64_t count = 0;
  bool finished = false;

  ~Impl() {
    sws_freeContext(sws);
    avcodec_free_context(&codec);
    if (format) {
      if (format->pb) avio_closep(&format->pb);
      avformat_free_context(format);
    }
  }

  void drain() {
    Packet packet(av_packet_alloc());
    while (true) {
      const int rc = avcodec_receive_packet(codec, packet.get());
      if (rc == AVERROR(EAGAIN) || rc == AVERROR_EOF) return;
      check(rc >= 0, path, ": encoding failed: ", av_error(rc));
      av_packet_rescale_ts(packet.get(), codec->time_base, stream->time_base);
      packet->stream_index = stream->index;
      const int w = av_interleaved_write_frame(format, packet.get());
      check(w >= 0, path, ": cannot write a packet: ", av_error(w));
    }
  }
};

Writer::Writer(const std::string& path, int width, int height, const WriterOptions& options)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.path = path;
  m.width = width;
  m.height = height;
  check(width > 0 && height > 0 && width % 2 == 0 && height % 2 == 0, path, ": video size ", width, "x", height,
        " must be positive and even (yuv420p)");
  check(options.fps > 0, path, ": fps must be positive, got ", options.fps);
  const AVCodec* encoder = nullptr;
  if (options.codec == "auto") {
    for (const char* name : {"libx264", "libsvtav1", "libaom-av1", "mpeg4"})
      if ((encoder = avcodec_find_encoder_by_name(name))) break;
  } else {
    encoder = avcodec_find_encoder_by_name(options.codec.c_str());
  }
  check(encoder != nullptr, path, ": no video encoder '", options.codec, "' in this FFmpeg");
  m.encoder = encoder->name;
  m.out = std::make_unique<fs::AtomicPath>(path);
  int rc = avformat_alloc_output_context2(&m.format, nullptr, "mp4", m.out->tmp().c_str());
  check(rc >= 0 && m.format, path, ": cannot set up the MP4 muxer: ", av_error(rc));
  m.stream = avformat_new_stream(m.format, nullptr);
  m.codec = avcodec_alloc_context3(encoder);
  check(m.stream && m.codec, path, ": cannot set up the encoder");
  m.codec->width = width;
  m.codec->height = height;
  m.codec->pix_fmt = AV_PIX_FMT_YUV420P;
  const AVRational rate = av_d2q(options.fps, 100000);
  m.codec->time_base = av_inv_q(rate);
  m.codec->framerate = rate;
  m.codec->gop_size = options.keyframe_interval;
  m.codec->max_b_frames = 0;
  m.codec->thread_count = 1;
  if (m.format->oformat->flags & AVFMT_GLOBALHEADER) m.codec->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
  const std::string crf = std::to_string(options.crf);
  if (m.encoder == "libx264") {
    av_opt_set(m.codec->priv_data, "preset", "veryfast", 0);
    av_opt_set(m.codec->priv_data, "crf", crf.c_str(), 0);
  } else if (m.encoder == "libsvtav1" || m.encoder == "libaom-av1") {
    av_opt_set(m.codec->priv_data, "crf", crf.c_str(), 0);
    av_opt_set(m.codec->priv_data, m.encoder == "libsvtav1" ? "preset" : "cpu-used", "8", 0);
  }
  rc = avcodec_open2(m.codec, encoder, nullptr);
  check(rc >= 0, path, ": cannot open the ", m.encoder, " encoder: ", av_error(rc));
  check(avcodec_parameters_from_context(m.stream->codecpar, m.codec) >= 0, path, ": cannot set the stream parameters");
  m.stream->time_base = m.codec->time_base;
  m.stream->avg_frame_rate = rate;
  rc = avio_open(&m.format->pb, m.out->tmp().c_str(), AVIO_FLAG_WRITE);
  check(rc >= 0, path, ": cannot create ", m.out->tmp(), ": ", av_error(rc));
  rc = avformat_write_header(m.format, nullptr);
  check(rc >= 0, path, ": cannot write the MP4 header: ", av_error(rc));
  m.frame.reset(av_frame_alloc());
  m.frame->format = AV_PIX_FMT_YUV420P;
  m.frame->width = width;
  m.frame->height = height;
  check(av_frame_get_buffer(m.frame.get(), 0) >= 0, path, ": cannot allocate a frame");
  m.sws = sws_getContext(width, height, AV_PIX_FMT_RGB24, width, height, AV_PIX_FMT_YUV420P, SWS_BILINEAR, nullptr,
                         nullptr, nullptr);
  check(m.sws != nullptr, path, ": cannot set up RGB to yuv420p conversion");
}

Writer::~Writer() = default;

void Writer::add(const uint8_t* rgb) {
  Impl& m = *impl_;
  check(!m.finished, m.path, ": frame added after finish()");
  check(av_frame_make_writable(m.frame.get()) >= 0, m.path, ": frame buffer not writable");
  const uint8_t* src[1] = {rgb};
  const int stride[1] = {3 * m.width};
  sws_scale(m.sws, src, stride, 0, m.height, m.frame->data, m.frame->linesize);
  m.frame->pts = m.count++;
  const int rc = avcodec_send_frame(m.codec, m.frame.get());
  check(rc >= 0, m.path, ": cannot encode frame ", m.count - 1, ": ", av_error(rc));
  m.drain();
}

void Writer::finish() {
  Impl& m = *impl_;
  if (m.finished) return;
  check(m.count > 0, m.path, ": a video needs at least one frame");
  avcodec_send_frame(m.codec, nullptr);
  m.drain();
  const int rc = av_write_trailer(m.format);
  check(rc >= 0, m.path, ": cannot finish the MP4: ", av_error(rc));
  avio_closep(&m.format->pb);
  m.out->commit();
  m.finished = true;
}

std::string Writer::codec() const { return impl_->encoder; }
int64_t Writer::frames() const { return impl_->count; }

}  // namespace egowam::io::video
