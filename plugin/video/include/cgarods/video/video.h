// Video capture and still images (target cgarods::video, built with CGAROD_WITH_VIDEO=ON):
// OpenCV's VideoWriter (FFmpeg) and PNG writer. It needs neither Bullet nor EGL: it takes RGB or
// RGBA frames from anywhere, the off-screen renderer of cgarods/render/renderer.h or an app's own
// (bottomUp for glReadPixels' order).
//
//     cgarods::VideoRecorder video("out.mp4", 640, 480, 30);
//     video.addFrame(renderer.finish().data(), 3);
#pragma once

#include <cstdint>
#include <memory>
#include <string>

namespace cgarods {

/// A video file written frame by frame with OpenCV (.mp4: MPEG-4 part 2, the default; .avi:
/// Motion JPEG). Throws std::runtime_error naming the file if it cannot be opened.
class VideoRecorder {
public:
    VideoRecorder(const std::string& file, int width, int height, double fps);
    ~VideoRecorder();
    /// A frame of width x height pixels, `channels` 3 (RGB) or 4 (RGBA), rows top to bottom
    /// unless bottomUp (glReadPixels' order). Throws std::invalid_argument on a bad channel count.
    void addFrame(const std::uint8_t* pixels, int channels, bool bottomUp = false);
    int frames() const { return m_frames; }
    const std::string& file() const { return m_file; }
    /// Finishes the file (also done by the destructor).
    void close();

    struct Writer;

private:
    std::string m_file;
    int m_width, m_height, m_frames = 0;
    std::unique_ptr<Writer> m_writer;
};

/// Writes an RGB image (rows top to bottom) as a PNG. Throws std::runtime_error naming the file.
void writePng(const std::string& file, const std::uint8_t* rgb, int width, int height);

}  // namespace cgarods
