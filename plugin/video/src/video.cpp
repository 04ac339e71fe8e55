// Video and still images through OpenCV.
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <cmath>
#include <filesystem>

#include "cgarods/video/video.h"

namespace cgarods {

struct VideoRecorder::Writer {
    cv::VideoWriter writer;
    cv::Mat bgr;
};

VideoRecorder::VideoRecorder(const std::string& file, int width, int height, double fps)
    : m_file(file), m_width(width), m_height(height), m_writer(std::make_unique<Writer>()) {
    if (width < 2 || height < 2 || !(fps > 0) || !std::isfinite(fps))
        throw std::invalid_argument("VideoRecorder: width and height must be >= 2 and fps > 0");
    const std::string ext = std::filesystem::path(file).extension().string();
    const int fourcc = ext == ".avi" ? cv::VideoWriter::fourcc('M', 'J', 'P', 'G') : cv::VideoWriter::fourcc('m', 'p', '4', 'v');
    if (!m_writer->writer.open(file, cv::CAP_FFMPEG, fourcc, fps, cv::Size(width, height), true))
        throw std::runtime_error(file + ": OpenCV cannot write this video (its FFmpeg backend, " +
                                 (ext == ".avi" ? std::string("MJPG") : std::string("mp4v")) + ")");
}

VideoRecorder::~VideoRecorder() { close(); }

void VideoRecorder::addFrame(const std::uint8_t* pixels, int channels, bool bottomUp) {
    if (channels != 3 && channels != 4) throw std::invalid_argument("VideoRecorder::addFrame: channels must be 3 (RGB) or 4 (RGBA)");
    if (!m_writer->writer.isOpened()) throw std::runtime_error(m_file + ": the video is closed");
    const cv::Mat frame(m_height, m_width, channels == 3 ? CV_8UC3 : CV_8UC4, const_cast<std::uint8_t*>(pixels));
    cv::cvtColor(frame, m_writer->bgr, channels == 3 ? cv::COLOR_RGB2BGR : cv::COLOR_RGBA2BGR);
    if (bottomUp) cv::flip(m_writer->bgr, m_writer->bgr, 0);
    m_writer->writer.write(m_writer->bgr);
    ++m_frames;
}

void VideoRecorder::close() {
    if (m_writer && m_writer->writer.isOpened()) m_writer->writer.release();
}

void writePng(const std::string& file, const std::uint8_t* rgb, int width, int height) {
    const cv::Mat frame(height, width, CV_8UC3, const_cast<std::uint8_t*>(rgb));
    cv::Mat bgr;
    cv::cvtColor(frame, bgr, cv::COLOR_RGB2BGR);
    if (!cv::imwrite(file, bgr)) throw std::runtime_error(file + ": cannot write the PNG");
}

}  // namespace cgarods
