#include "movie_decoder.h"

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/error.h>
#include <libswscale/swscale.h>
}

#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>

namespace leapscope::test {

namespace {

struct Decoder {
    std::string path;
    AVFormatContext* format = nullptr;
    AVCodecContext* codec = nullptr;
    SwsContext* sws = nullptr;
    AVFrame* frame = nullptr;
    AVPacket* packet = nullptr;
    int stream = -1;

    ~Decoder() {
        avformat_close_input(&format);
        avcodec_free_context(&codec);
        sws_freeContext(sws);
        av_frame_free(&frame);
        av_packet_free(&packet);
    }

    void check(int rc, const std::string& what) const {
        if (rc >= 0) return;
        char text[AV_ERROR_MAX_STRING_SIZE] = {};
        av_strerror(rc, text, sizeof text);
        throw std::runtime_error(path + ": " + what + ": " + text);
    }

    void open(DecodedMovie& m) {
        check(avformat_open_input(&format, path.c_str(), nullptr, nullptr), "cannot open");
        check(avformat_find_stream_info(format, nullptr), "no stream information");
        const AVCodec* c = nullptr;
        stream = av_find_best_stream(format, AVMEDIA_TYPE_VIDEO, -1, -1, &c, 0);
        check(stream, "no video stream");
        codec = avcodec_alloc_context3(c);
        check(avcodec_parameters_to_context(codec, format->streams[stream]->codecpar),
              "bad stream parameters");
        check(avcodec_open2(codec, c, nullptr), "cannot open the decoder");
        m.width = codec->width;
        m.height = codec->height;
        m.fps = av_q2d(format->streams[stream]->avg_frame_rate);
        m.codec = c->name;
        frame = av_frame_alloc();
        packet = av_packet_alloc();
    }

    void receive(DecodedMovie& m) {
        for (;;) {
            const int rc = avcodec_receive_frame(codec, frame);
            if (rc == AVERROR(EAGAIN) || rc == AVERROR_EOF) return;
            check(rc, "cannot decode");
            sws =
                sws_getCachedContext(sws, frame->width, frame->height, AVPixelFormat(frame->format),
                                     frame->width, frame->height, AV_PIX_FMT_RGB24,
                                     SWS_BILINEAR | SWS_ACCURATE_RND, nullptr, nullptr, nullptr);
            std::vector<uint8_t> rgb(size_t(frame->width) * frame->height * 3);
            // Four planes' worth: sws_scale reads four entries of each, whatever the format.
            uint8_t* dst[4] = {rgb.data(), nullptr, nullptr, nullptr};
            const int stride[4] = {3 * frame->width, 0, 0, 0};
            sws_scale(sws, frame->data, frame->linesize, 0, frame->height, dst, stride);
            m.frames.push_back(std::move(rgb));
        }
    }
};

}  // namespace

DecodedMovie decodeMovie(const std::string& path) {
    DecodedMovie m;
    Decoder d;
    d.path = path;
    d.open(m);
    while (av_read_frame(d.format, d.packet) >= 0) {
        if (d.packet->stream_index == d.stream) {
            d.check(avcodec_send_packet(d.codec, d.packet), "cannot decode");
            d.receive(m);
        }
        av_packet_unref(d.packet);
    }
    d.check(avcodec_send_packet(d.codec, nullptr), "cannot flush the decoder");
    d.receive(m);
    return m;
}

double psnr(const std::vector<uint8_t>& a, const std::vector<uint8_t>& b) {
    if (a.size() != b.size() || a.empty()) throw std::invalid_argument("psnr: sizes differ");
    double sum = 0.0;
    for (size_t i = 0; i < a.size(); ++i) {
        const double d = double(a[i]) - double(b[i]);
        sum += d * d;
    }
    if (sum == 0.0) return std::numeric_limits<double>::infinity();
    return 10.0 * std::log10(255.0 * 255.0 / (sum / a.size()));
}

}  // namespace leapscope::test
