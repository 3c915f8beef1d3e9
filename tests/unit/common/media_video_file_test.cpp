// The media component against the real ffmpeg: a video with a PCM audio track written and read
// back (size, rate, frame count, the frames at the coder's quality, scaled frames, the audio to
// the sample), WAV files byte by byte, and every error naming what it is about.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "image_test_patterns.hpp"
#include "soi/common/media/video_file.hpp"

namespace soi::media {
namespace {

namespace fs = std::filesystem;

constexpr int kWidth = 64, kHeight = 48, kFrames = 10, kRate = 48000;
constexpr double kFps = 25;
constexpr std::size_t kClickAt = 7777;  // the click's sample index

// Frame k: a textured picture panned by 2k pixels (every frame differs, like a moving camera).
std::vector<image::Image> MakeFrames(int width, int height, int count) {
  const image::Image wide =
      image::testing::TexturedImage(width + 2 * count, height, image::PixelFormat::kRgb8, 7);
  std::vector<image::Image> out;
  for (int k = 0; k < count; ++k) {
    image::Image f(width, height, image::PixelFormat::kRgb8);
    for (int y = 0; y < height; ++y)
      std::memcpy(f.row(y), wide.row(y) + 3 * 2 * k, static_cast<std::size_t>(width) * 3);
    out.push_back(std::move(f));
  }
  return out;
}

// A 440 Hz tone with a click on one sample.
AudioTrack MakeAudio(double seconds) {
  AudioTrack t;
  t.rate = kRate;
  t.samples.resize(static_cast<std::size_t>(std::lround(seconds * kRate)));
  for (std::size_t k = 0; k < t.samples.size(); ++k)
    t.samples[k] =
        static_cast<float>(0.2 * std::sin(2 * M_PI * 440 * static_cast<double>(k) / kRate));
  if (kClickAt < t.samples.size()) t.samples[kClickAt] += 0.7f;
  return t;
}

double Psnr(const cv::Mat& a, const cv::Mat& b) {
  return cv::PSNR(a, b);
}

std::string ReadBytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

class VideoFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("soi_media_test_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Writes `frames` to `out`, with `wav` as the audio track when given.
  void WriteVideo(const fs::path& out, const std::vector<image::Image>& frames,
                  const fs::path& wav = {}) {
    VideoWriterOptions o;
    o.audio_wav = wav;
    Result<VideoWriter> w = VideoWriter::Open(out, frames[0].width(), frames[0].height(), kFps, o);
    ASSERT_TRUE(w.ok()) << w.status().ToString();
    for (const image::Image& f : frames) ASSERT_TRUE(w->Write(f).ok());
    const Status s = w->Finish();
    ASSERT_TRUE(s.ok()) << s.ToString();
  }

  fs::path dir_;
};

TEST_F(VideoFileTest, RoundTripWithAudio) {
  const std::vector<image::Image> frames = MakeFrames(kWidth, kHeight, kFrames);
  const AudioTrack audio = MakeAudio(kFrames / kFps);
  const fs::path wav = dir_ / "a.wav", mkv = dir_ / "v.mkv";
  ASSERT_TRUE(WriteWav(wav, audio).ok());
  WriteVideo(mkv, frames, wav);

  Result<VideoInfo> info = ProbeVideo(mkv);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  EXPECT_EQ(info->width, kWidth);
  EXPECT_EQ(info->height, kHeight);
  EXPECT_DOUBLE_EQ(info->fps, kFps);
  EXPECT_EQ(info->frames, kFrames);
  EXPECT_TRUE(info->has_audio);
  EXPECT_EQ(info->audio_rate, kRate);
  EXPECT_EQ(info->video_codec, "h264");
  EXPECT_EQ(info->audio_codec, "pcm_s16le");

  Result<std::vector<image::Image>> back = ReadVideoFrames(mkv);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  ASSERT_EQ(back->size(), frames.size());
  for (std::size_t k = 0; k < frames.size(); ++k) {
    ASSERT_EQ((*back)[k].format(), image::PixelFormat::kRgb8);
    ASSERT_EQ((*back)[k].width(), kWidth);
    ASSERT_EQ((*back)[k].height(), kHeight);
    // crf 14 with 4:2:0 chroma: well above 30 dB; a swapped or shifted frame is near 15 dB.
    const double p = Psnr((*back)[k].AsMat(), frames[k].AsMat());
    EXPECT_GT(p, 32.0) << "frame " << k;
    if (k > 0) {
      EXPECT_LT(Psnr((*back)[k].AsMat(), frames[k - 1].AsMat()), p - 5) << "frame " << k;
    }
  }

  // The PCM track comes back sample for sample: the click where it was written.
  Result<AudioTrack> a = ReadAudio(mkv);
  ASSERT_TRUE(a.ok()) << a.status().ToString();
  EXPECT_EQ(a->rate, kRate);
  ASSERT_GE(a->samples.size(), audio.samples.size() - 1);
  EXPECT_LE(a->samples.size(), audio.samples.size() + kRate / 100);
  std::size_t loudest = 0;
  for (std::size_t k = 0; k < a->samples.size(); ++k)
    if (std::abs(a->samples[k]) > std::abs(a->samples[loudest])) loudest = k;
  EXPECT_LE(std::abs(static_cast<long>(loudest) - static_cast<long>(kClickAt)), 1);
  EXPECT_NEAR(a->samples[kClickAt], audio.samples[kClickAt], 1e-3);
  double worst = 0;
  for (std::size_t k = 0; k < std::min(a->samples.size(), audio.samples.size()); ++k)
    worst = std::max(worst, static_cast<double>(std::abs(a->samples[k] - audio.samples[k])));
  EXPECT_LT(worst, 1e-3);  // 16-bit quantisation, no resampling, no delay
}

TEST_F(VideoFileTest, ScalesFramesOnRead) {
  const std::vector<image::Image> frames = MakeFrames(kWidth, kHeight, 4);
  const fs::path mkv = dir_ / "v.mkv";
  WriteVideo(mkv, frames);
  Result<std::vector<image::Image>> half = ReadVideoFrames(mkv, kWidth / 2, kHeight / 2);
  ASSERT_TRUE(half.ok()) << half.status().ToString();
  ASSERT_EQ(half->size(), frames.size());
  for (std::size_t k = 0; k < frames.size(); ++k) {
    ASSERT_EQ((*half)[k].width(), kWidth / 2);
    ASSERT_EQ((*half)[k].height(), kHeight / 2);
    cv::Mat want;
    cv::resize(frames[k].AsMat(), want, cv::Size(kWidth / 2, kHeight / 2), 0, 0, cv::INTER_AREA);
    EXPECT_GT(Psnr((*half)[k].AsMat(), want), 30.0) << "frame " << k;
  }
  // One dimension given: the other as stored.
  Result<std::vector<image::Image>> wide = ReadVideoFrames(mkv, 2 * kWidth, 0);
  ASSERT_TRUE(wide.ok()) << wide.status().ToString();
  ASSERT_EQ(wide->size(), frames.size());
  EXPECT_EQ((*wide)[0].width(), 2 * kWidth);
  EXPECT_EQ((*wide)[0].height(), kHeight);
}

TEST_F(VideoFileTest, OddSizesArePaddedToEven) {
  const std::vector<image::Image> frames = MakeFrames(kWidth - 1, kHeight - 1, 3);
  const fs::path mkv = dir_ / "odd.mkv";
  WriteVideo(mkv, frames);
  Result<std::vector<image::Image>> back = ReadVideoFrames(mkv);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  ASSERT_EQ(back->size(), frames.size());
  ASSERT_EQ((*back)[0].width(), kWidth);
  ASSERT_EQ((*back)[0].height(), kHeight);
  const cv::Rect inner(0, 0, kWidth - 1, kHeight - 1);
  for (std::size_t k = 0; k < frames.size(); ++k)
    EXPECT_GT(Psnr((*back)[k].AsMat()(inner), frames[k].AsMat()), 30.0) << "frame " << k;
}

TEST_F(VideoFileTest, VideoWithoutAudio) {
  const fs::path mkv = dir_ / "silent.mkv";
  WriteVideo(mkv, MakeFrames(kWidth, kHeight, 2));
  Result<VideoInfo> info = ProbeVideo(mkv);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  EXPECT_FALSE(info->has_audio);
  EXPECT_EQ(info->frames, 2);
  Result<AudioTrack> a = ReadAudio(mkv);
  ASSERT_FALSE(a.ok());
  EXPECT_EQ(a.status().code(), StatusCode::kNotFound);
  EXPECT_NE(a.status().message().find(mkv.string()), std::string::npos) << a.status().message();
}

TEST_F(VideoFileTest, MissingFileIsNotFoundNamingIt) {
  const fs::path missing = dir_ / "no_such_video.mkv";
  Result<VideoInfo> info = ProbeVideo(missing);
  ASSERT_FALSE(info.ok());
  EXPECT_EQ(info.status().code(), StatusCode::kNotFound);
  EXPECT_NE(info.status().message().find("no_such_video.mkv"), std::string::npos);
  Result<std::vector<image::Image>> frames = ReadVideoFrames(missing);
  ASSERT_FALSE(frames.ok());
  EXPECT_EQ(frames.status().code(), StatusCode::kNotFound);
  EXPECT_NE(frames.status().message().find("no_such_video.mkv"), std::string::npos);
  Result<AudioTrack> audio = ReadAudio(missing);
  ASSERT_FALSE(audio.ok());
  EXPECT_EQ(audio.status().code(), StatusCode::kNotFound);
  EXPECT_NE(audio.status().message().find("no_such_video.mkv"), std::string::npos);
}

TEST_F(VideoFileTest, GarbageFileIsAnErrorNamingIt) {
  const fs::path junk = dir_ / "junk.mkv";
  {
    std::mt19937 rng(3);
    std::ofstream out(junk, std::ios::binary);
    for (int k = 0; k < 4096; ++k) out.put(static_cast<char>(rng() & 0xff));
  }
  Result<VideoInfo> info = ProbeVideo(junk);
  ASSERT_FALSE(info.ok());
  EXPECT_NE(info.status().message().find("junk.mkv"), std::string::npos) << info.status().message();
  Result<std::vector<image::Image>> frames = ReadVideoFrames(junk);
  ASSERT_FALSE(frames.ok());
  EXPECT_NE(frames.status().message().find("junk.mkv"), std::string::npos);
  Result<AudioTrack> audio = ReadAudio(junk);
  ASSERT_FALSE(audio.ok());
  EXPECT_NE(audio.status().message().find("junk.mkv"), std::string::npos);

  // A file that decodes but has no video (a WAV) is refused by name too.
  const fs::path wav = dir_ / "only_audio.wav";
  ASSERT_TRUE(WriteWav(wav, MakeAudio(0.2)).ok());
  Result<VideoInfo> w = ProbeVideo(wav);
  ASSERT_FALSE(w.ok());
  EXPECT_NE(w.status().message().find("only_audio.wav"), std::string::npos);
  EXPECT_NE(w.status().message().find("no video"), std::string::npos) << w.status().message();
}

TEST_F(VideoFileTest, WriterRefusesWrongFramesAndKeepsGoing) {
  const fs::path mkv = dir_ / "v.mkv";
  Result<VideoWriter> w = VideoWriter::Open(mkv, kWidth, kHeight, kFps);
  ASSERT_TRUE(w.ok()) << w.status().ToString();
  const std::vector<image::Image> frames = MakeFrames(kWidth, kHeight, 3);
  ASSERT_TRUE(w->Write(frames[0]).ok());
  const Status small = w->Write(MakeFrames(kWidth - 2, kHeight, 1)[0]);
  EXPECT_EQ(small.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(small.message().find("64 x 48"), std::string::npos) << small.message();
  EXPECT_NE(small.message().find("v.mkv"), std::string::npos) << small.message();
  const Status gray = w->Write(image::Image(kWidth, kHeight, image::PixelFormat::kGray8));
  EXPECT_EQ(gray.code(), StatusCode::kInvalidArgument);
  ASSERT_TRUE(w->Write(frames[1]).ok());
  ASSERT_TRUE(w->Write(frames[2]).ok());
  ASSERT_TRUE(w->Finish().ok());
  EXPECT_TRUE(w->Finish().ok());  // twice is harmless
  EXPECT_EQ(w->Write(frames[0]).code(), StatusCode::kFailedPrecondition);
  // The refused frames were not written: three frames, the right ones.
  Result<std::vector<image::Image>> back = ReadVideoFrames(mkv);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  ASSERT_EQ(back->size(), 3u);
  EXPECT_GT(Psnr((*back)[1].AsMat(), frames[1].AsMat()), 32.0);
}

TEST_F(VideoFileTest, WriterOpenValidatesItsArguments) {
  EXPECT_EQ(VideoWriter::Open(dir_ / "a.mkv", 1, kHeight, kFps).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(VideoWriter::Open(dir_ / "a.mkv", kWidth, kHeight, 0).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(VideoWriter::Open(dir_ / "a.mkv", kWidth, kHeight, std::nan("")).status().code(),
            StatusCode::kInvalidArgument);
}

TEST_F(VideoFileTest, FfmpegFailuresSayWhatFfmpegSaid) {
  // An encoder ffmpeg does not have: the write or the finish fails, naming the file and the
  // encoder (ffmpeg's own message).
  {
    VideoWriterOptions o;
    o.codec = "no_such_encoder";
    Result<VideoWriter> w = VideoWriter::Open(dir_ / "bad.mkv", kWidth, kHeight, kFps, o);
    ASSERT_TRUE(w.ok()) << w.status().ToString();
    Status s = Status::Ok();
    for (const image::Image& f : MakeFrames(kWidth, kHeight, 3))
      if (s = w->Write(f); !s.ok()) break;
    if (s.ok()) s = w->Finish();
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message().find("bad.mkv"), std::string::npos) << s.message();
    EXPECT_NE(s.message().find("no_such_encoder"), std::string::npos) << s.message();
  }
  // An audio file that is not there.
  {
    VideoWriterOptions o;
    o.audio_wav = dir_ / "missing_audio.wav";
    Result<VideoWriter> w = VideoWriter::Open(dir_ / "v.mkv", kWidth, kHeight, kFps, o);
    ASSERT_TRUE(w.ok()) << w.status().ToString();
    Status s = Status::Ok();
    for (const image::Image& f : MakeFrames(kWidth, kHeight, 3))
      if (s = w->Write(f); !s.ok()) break;
    if (s.ok()) s = w->Finish();
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message().find("missing_audio.wav"), std::string::npos) << s.message();
  }
}

TEST_F(VideoFileTest, MovedWriterFinishesOnce) {
  const fs::path mkv = dir_ / "moved.mkv";
  std::optional<VideoWriter> held;
  {
    Result<VideoWriter> w = VideoWriter::Open(mkv, kWidth, kHeight, kFps);
    ASSERT_TRUE(w.ok());
    held.emplace(std::move(*w));
  }  // the moved-from writer's destructor must not close the pipe
  for (const image::Image& f : MakeFrames(kWidth, kHeight, 2)) ASSERT_TRUE(held->Write(f).ok());
  held.reset();  // the destructor finishes the file
  Result<VideoInfo> info = ProbeVideo(mkv);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  EXPECT_EQ(info->frames, 2);
}

TEST_F(VideoFileTest, WavFileBytes) {
  AudioTrack t;
  t.rate = 16000;
  t.samples = {0.0f, 0.5f, -0.5f, 2.0f, -2.0f, 1.0f};
  const fs::path wav = dir_ / "t.wav";
  ASSERT_TRUE(WriteWav(wav, t).ok());
  const std::string b = ReadBytes(wav);
  ASSERT_EQ(b.size(), 44u + 2 * t.samples.size());
  auto u32 = [&](std::size_t at) {
    std::uint32_t v = 0;
    for (int k = 3; k >= 0; --k) v = v << 8 | static_cast<std::uint8_t>(b[at + k]);
    return v;
  };
  auto s16 = [&](std::size_t at) {
    return static_cast<std::int16_t>(static_cast<std::uint8_t>(b[at]) |
                                     static_cast<std::uint8_t>(b[at + 1]) << 8);
  };
  EXPECT_EQ(b.substr(0, 4), "RIFF");
  EXPECT_EQ(u32(4), 36u + 2 * t.samples.size());
  EXPECT_EQ(b.substr(8, 8), "WAVEfmt ");
  EXPECT_EQ(u32(16), 16u);
  EXPECT_EQ(s16(20), 1);  // PCM
  EXPECT_EQ(s16(22), 1);  // mono
  EXPECT_EQ(u32(24), 16000u);
  EXPECT_EQ(u32(28), 32000u);
  EXPECT_EQ(s16(32), 2);
  EXPECT_EQ(s16(34), 16);
  EXPECT_EQ(b.substr(36, 4), "data");
  EXPECT_EQ(u32(40), 2 * t.samples.size());
  const std::vector<int> want = {0, 16384, -16384, 32767, -32767, 32767};  // clipped to [-1, 1]
  for (std::size_t k = 0; k < want.size(); ++k)
    EXPECT_NEAR(s16(44 + 2 * k), want[k], 1) << "sample " << k;
  EXPECT_EQ(b.size(), 44u + 2 * t.samples.size());  // duration() agrees with the data
  EXPECT_DOUBLE_EQ(t.duration(), 6.0 / 16000);
}

TEST_F(VideoFileTest, WavErrors) {
  AudioTrack bad;
  bad.rate = 0;
  bad.samples = {0.1f};
  EXPECT_EQ(WriteWav(dir_ / "r.wav", bad).code(), StatusCode::kInvalidArgument);
  EXPECT_DOUBLE_EQ(bad.duration(), 0.0);
  const Status s = WriteWav(dir_ / "no_dir" / "x.wav", MakeAudio(0.01));
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.code(), StatusCode::kIoError);
  EXPECT_NE(s.message().find("x.wav"), std::string::npos) << s.message();
}

}  // namespace
}  // namespace soi::media
