#include "app/movie_writer.h"

#include "renderer/util/atomic_file.h"
#include "renderer/util/file_error.h"

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/error.h>
#include <libavutil/imgutils.h>
#include <libavutil/log.h>
#include <libswscale/swscale.h>
}

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <vector>

namespace leapscope {

namespace fs = std::filesystem;

namespace {

// x264's output depends on its thread count (frame threads see fewer reference rows), so the
// encoder gets a fixed count rather than one per core: the same movie on every machine.
constexpr int kEncoderThreads = 4;

std::string avError(int code) {
    char text[AV_ERROR_MAX_STRING_SIZE] = {};
    av_strerror(code, text, sizeof text);
    return text;
}

void check(int rc, const fs::path& file, const std::string& what) {
    if (rc < 0) throw FileError(file, what + ": " + avError(rc));
}

// libx264 only: the settings (crf, preset, threads) and the determinism are x264's; another
// H.264 encoder would ignore them.
const AVCodec* h264Encoder() { return avcodec_find_encoder_by_name("libx264"); }

// The pattern's one conversion, or a FileError saying what is wrong with it.
void checkPattern(const std::string& pattern) {
    int conversions = 0;
    for (size_t i = 0; i < pattern.size(); ++i) {
        if (pattern[i] != '%') continue;
        if (i + 1 < pattern.size() && pattern[i + 1] == '%') {
            ++i;
            continue;
        }
        size_t j = i + 1;
        while (j < pattern.size() && j < i + 3 && std::isdigit(uint8_t(pattern[j]))) ++j;
        if (j >= pattern.size() || pattern[j] != 'd') {
            throw FileError(pattern,
                            "not a frame pattern: each '%' must start %d, %4d or %04d (at most "
                            "two digits), or be '%%' for a percent sign");
        }
        ++conversions;
        i = j;
    }
    if (conversions != 1) {
        throw FileError(pattern, "a frame pattern needs exactly one %d-style conversion, found " +
                                     std::to_string(conversions));
    }
}

void checkSize(const fs::path& path, int frame, int w, int h, const MovieSettings& s) {
    if (w != s.width || h != s.height) {
        throw FileError(path, "frame " + std::to_string(frame) + " is " + std::to_string(w) + "x" +
                                  std::to_string(h) + ", the movie " + std::to_string(s.width) +
                                  "x" + std::to_string(s.height));
    }
}

}  // namespace

bool isFramePattern(const std::string& path) { return path.find('%') != std::string::npos; }

std::string framePath(const std::string& pattern, int index) {
    checkPattern(pattern);
    // Measured first: a wide conversion (%99d) must not be cut off, extension and all.
    const int n = std::snprintf(nullptr, 0, pattern.c_str(), index);
    std::vector<char> text(size_t(std::max(n, 0)) + 1);
    std::snprintf(text.data(), text.size(), pattern.c_str(), index);
    return text.data();
}

void checkMovieOutput(const std::string& path, int width, int height) {
    if (isFramePattern(path)) {
        const std::string first = framePath(path, 0);
        checkWritable(first);
        checkImageWriter(first);
        if (fs::exists(first)) {
            throw FileError(first,
                            "the sequence's first frame exists: remove the old frames or choose "
                            "another pattern (frames are never overwritten)");
        }
        return;
    }
    checkWritable(path);
    // An image name without its %d (frame.png) would otherwise become an MP4 so named.
    std::string ext = fs::path(path).extension().string();
    for (char& c : ext) c = char(std::tolower(uint8_t(c)));
    if (ext != ".mp4") {
        throw FileError(path,
                        "a movie is an .mp4, or an image sequence named with a frame "
                        "pattern such as frames/%04d.png");
    }
    if (!av_guess_format("mp4", nullptr, nullptr)) {
        throw FileError(path, "this libavformat has no MP4 muxer");
    }
    if (!h264Encoder()) {
        throw FileError(path,
                        "this libavcodec has no libx264 (H.264) encoder; "
                        "write an image sequence instead, e.g. frames/%04d.png");
    }
    if (width <= 0 || height <= 0 || width % 2 || height % 2) {
        throw FileError(path,
                        "an H.264 MP4 (yuv420p, chroma at half the resolution) needs an "
                        "even width and height, not " +
                            std::to_string(width) + "x" + std::to_string(height));
    }
}

// ---- MP4: libx264 through libavcodec, libswscale to yuv420p, libavformat's muxer ----------

class MovieWriter::Encoder {
  public:
    Encoder(const fs::path& target, const MovieSettings& s)
        : target_(target), file_(target, ".mp4") {
        av_log_set_level(AV_LOG_ERROR);  // x264's statistics are not ours to print
        try {
            open(s);
        } catch (...) {
            release();  // the destructor does not run for a constructor that throws
            throw;
        }
    }

    ~Encoder() { release(); }  // then file_ removes the temporary unless it was published

    Encoder(const Encoder&) = delete;
    Encoder& operator=(const Encoder&) = delete;

    void add(const uint8_t* rgba, int index) {
        check(av_frame_make_writable(frame_), target_, "cannot write a frame");
        // Four planes' worth: sws_scale reads four entries of each, whatever the format.
        const uint8_t* rows[4] = {rgba, nullptr, nullptr, nullptr};
        const int stride[4] = {4 * frame_->width, 0, 0, 0};
        sws_scale(sws_, rows, stride, 0, frame_->height, frame_->data, frame_->linesize);
        frame_->pts = index;
        send(frame_);
    }

    void finish() {
        send(nullptr);  // drains the frames the encoder holds back
        check(av_write_trailer(format_), target_, "cannot complete the MP4");
        check(avio_closep(&format_->pb), target_, "cannot write the MP4");
        file_.publish();
    }

  private:
    void open(const MovieSettings& s) {
        const AVCodec* codec = h264Encoder();
        // The format by name, whatever the file is called.
        check(avformat_alloc_output_context2(&format_, nullptr, "mp4", file_.temporary().c_str()),
              target_, "cannot set up the MP4 muxer");
        openCodec(codec, s);
        openStream();
        sws_ = sws_getContext(s.width, s.height, AV_PIX_FMT_RGBA, s.width, s.height,
                              AV_PIX_FMT_YUV420P, SWS_BILINEAR | SWS_ACCURATE_RND, nullptr, nullptr,
                              nullptr);
        frame_ = av_frame_alloc();
        packet_ = av_packet_alloc();
        if (!sws_ || !frame_ || !packet_) throw FileError(target_, "cannot set up the encoder");
        frame_->format = AV_PIX_FMT_YUV420P;
        frame_->width = s.width;
        frame_->height = s.height;
        check(av_frame_get_buffer(frame_, 0), target_, "cannot allocate a frame");
    }

    // Frees what was set up; each free takes null and nulls its pointer.
    void release() {
        if (format_ && format_->pb) avio_closep(&format_->pb);
        avformat_free_context(format_);
        format_ = nullptr;
        avcodec_free_context(&codec_);
        sws_freeContext(sws_);
        sws_ = nullptr;
        av_frame_free(&frame_);
        av_packet_free(&packet_);
    }

    void openCodec(const AVCodec* codec, const MovieSettings& s) {
        codec_ = avcodec_alloc_context3(codec);
        if (!codec_) throw FileError(target_, "cannot set up the H.264 encoder");
        const AVRational rate = av_d2q(s.fps, 1 << 16);
        codec_->width = s.width;
        codec_->height = s.height;
        codec_->pix_fmt = AV_PIX_FMT_YUV420P;
        codec_->time_base = av_inv_q(rate);
        codec_->framerate = rate;
        codec_->gop_size = std::max(1, int(std::lround(2.0 * s.fps)));  // a key frame each 2 s
        // libswscale's RGB to YUV is BT.601 in the limited range: say so, so that players
        // convert back with the same matrix.
        codec_->color_range = AVCOL_RANGE_MPEG;
        codec_->colorspace = AVCOL_SPC_SMPTE170M;
        codec_->color_primaries = AVCOL_PRI_SMPTE170M;
        codec_->color_trc = AVCOL_TRC_SMPTE170M;
        codec_->thread_count = kEncoderThreads;
        if (format_->oformat->flags & AVFMT_GLOBALHEADER) {
            codec_->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
        }
        AVDictionary* options = nullptr;
        av_dict_set(&options, "crf", std::to_string(s.crf).c_str(), 0);
        av_dict_set(&options, "preset", "medium", 0);
        const int rc = avcodec_open2(codec_, codec, &options);
        av_dict_free(&options);
        check(rc, target_, std::string("cannot open the H.264 encoder ") + codec->name);
    }

    void openStream() {
        stream_ = avformat_new_stream(format_, nullptr);
        if (!stream_) throw FileError(target_, "cannot add the video stream");
        check(avcodec_parameters_from_context(stream_->codecpar, codec_), target_,
              "cannot describe the video stream");
        stream_->time_base = codec_->time_base;
        stream_->avg_frame_rate = codec_->framerate;
        check(avio_open(&format_->pb, file_.temporary().c_str(), AVIO_FLAG_WRITE), target_,
              "cannot open " + file_.temporary().string());
        // +faststart: the index goes before the frames, so a player can start before the end
        // has arrived; it costs one more pass over the file at the end.
        AVDictionary* options = nullptr;
        av_dict_set(&options, "movflags", "+faststart", 0);
        const int rc = avformat_write_header(format_, &options);
        av_dict_free(&options);
        check(rc, target_, "cannot write the MP4 header");
    }

    void send(const AVFrame* frame) {
        check(avcodec_send_frame(codec_, frame), target_, "cannot encode a frame");
        for (;;) {
            const int rc = avcodec_receive_packet(codec_, packet_);
            if (rc == AVERROR(EAGAIN) || rc == AVERROR_EOF) return;
            check(rc, target_, "cannot encode a frame");
            av_packet_rescale_ts(packet_, codec_->time_base, stream_->time_base);
            packet_->stream_index = stream_->index;
            check(av_interleaved_write_frame(format_, packet_), target_, "cannot write a frame");
        }
    }

    fs::path target_;
    StagedFile file_;  // first: destroyed last, after libav has closed the temporary
    AVFormatContext* format_ = nullptr;
    AVCodecContext* codec_ = nullptr;
    AVStream* stream_ = nullptr;
    SwsContext* sws_ = nullptr;
    AVFrame* frame_ = nullptr;
    AVPacket* packet_ = nullptr;
};

// ---- Image sequence: every frame staged, all published by finish() -------------------------

class MovieWriter::Sequence {
  public:
    explicit Sequence(std::string pattern) : pattern_(std::move(pattern)) {}

    void add(const Image& frame, int index) {
        const std::string path = framePath(pattern_, index);
        writeImage(frame, stageImage(outputs_, path));
        ++frames_;
    }
    // Frames never overwrite: one that appeared while the movie was made (frame 0 was checked
    // at the start) stops the publication, and every staged frame goes.
    void finish() {
        for (int i = 0; i < frames_; ++i) {
            const std::string path = framePath(pattern_, i);
            if (std::filesystem::exists(path)) {
                throw FileError(path,
                                "appeared while the movie was made: frames are never "
                                "overwritten (nothing of the sequence was written)");
            }
        }
        outputs_.publish();
    }

  private:
    std::string pattern_;
    int frames_ = 0;
    OutputSet outputs_;
};

// ---- MovieWriter ------------------------------------------------------------------------------

MovieWriter::MovieWriter(const std::string& path, const MovieSettings& settings)
    : path_(path), settings_(settings) {
    checkMovieOutput(path, settings.width, settings.height);
    if (!(settings.fps > 0.0 && settings.fps <= 1000.0)) {
        throw FileError(path, "the frame rate must be in (0, 1000]");
    }
    if (isFramePattern(path)) {
        sequence_ = std::make_unique<Sequence>(path);
    } else {
        encoder_ = std::make_unique<Encoder>(path, settings);
    }
}

MovieWriter::~MovieWriter() = default;

void MovieWriter::add(const Image& frame) {
    checkSize(path_, frames_, frame.width, frame.height, settings_);
    if (sequence_) {
        sequence_->add(frame, frames_);
    } else {
        std::vector<uint8_t> rgba;
        toRgba8(frame, rgba);  // rounded as writeImage rounds
        encoder_->add(rgba.data(), frames_);
    }
    ++frames_;
}

void MovieWriter::add(const uint8_t* rgba, int width, int height) {
    checkSize(path_, frames_, width, height, settings_);
    if (sequence_) {
        // Back to float for writeImage, which rounds each value back to the same byte.
        sequence_->add(fromRgba8(rgba, width, height), frames_);
    } else {
        encoder_->add(rgba, frames_);
    }
    ++frames_;
}

void MovieWriter::finish() {
    if (finished_) return;
    if (frames_ == 0) throw FileError(path_, "a movie needs at least one frame");
    if (encoder_) encoder_->finish();
    if (sequence_) sequence_->finish();
    finished_ = true;
}

}  // namespace leapscope
