// Log-log plots (see plot.h).
#include "plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace cgarods::accuracy {

namespace {

cv::Scalar bgr(const std::array<int, 3>& rgb) { return cv::Scalar(rgb[2], rgb[1], rgb[0]); }

void marker(cv::Mat& img, cv::Point p, PlotSeries::Marker m, const cv::Scalar& c) {
    const int r = 5;
    switch (m) {
    case PlotSeries::Marker::Circle: cv::circle(img, p, r, c, 2, cv::LINE_AA); break;
    case PlotSeries::Marker::Square: cv::rectangle(img, p - cv::Point(r, r), p + cv::Point(r, r), c, 2, cv::LINE_AA); break;
    case PlotSeries::Marker::Triangle: {
        const std::vector<cv::Point> t{p + cv::Point(0, -r - 1), p + cv::Point(r + 1, r), p + cv::Point(-r - 1, r)};
        cv::polylines(img, t, true, c, 2, cv::LINE_AA);
        break;
    }
    case PlotSeries::Marker::Cross: cv::drawMarker(img, p, c, cv::MARKER_TILTED_CROSS, 2 * r + 2, 2, cv::LINE_AA); break;
    case PlotSeries::Marker::Diamond: cv::drawMarker(img, p, c, cv::MARKER_DIAMOND, 2 * r + 2, 2, cv::LINE_AA); break;
    }
}

}  // namespace

void writePlot(const std::string& file, const LogLogPlot& plot) {
    // Decades that hold every point.
    double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
    for (const PlotSeries& s : plot.series)
        for (const auto& [x, y] : s.points) {
            x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
        }
    for (double g : plot.guides) y0 = std::min(y0, g), y1 = std::max(y1, g);
    if (!(x0 > 0) || !(y0 > 0)) x0 = y0 = 1e-3, x1 = y1 = 1;
    const double lx0 = std::floor(std::log10(x0)), lx1 = std::ceil(std::log10(x1) + 1e-9);
    const double ly0 = std::floor(std::log10(y0)), ly1 = std::ceil(std::log10(y1) + 1e-9);
    const int left = 90, right = 250, top = 50, bottom = 70;
    const int W = plot.width, H = plot.height, pw = W - left - right, ph = H - top - bottom;
    auto px = [&](double x) { return left + static_cast<int>(std::lround((std::log10(x) - lx0) / std::max(1.0, lx1 - lx0) * pw)); };
    auto py = [&](double y) { return top + ph - static_cast<int>(std::lround((std::log10(y) - ly0) / std::max(1.0, ly1 - ly0) * ph)); };
    cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
    const cv::Scalar grid(225, 225, 225), axis(0, 0, 0), text(30, 30, 30);
    const int font = cv::FONT_HERSHEY_SIMPLEX;
    // Grid at every decade (labelled) and its 2..9 multiples.
    for (double e = lx0; e <= lx1; ++e) {
        for (int m = 1; m < 10 && e + std::log10(m) <= lx1; ++m) {
            const int x = px(m * std::pow(10, e));
            cv::line(img, {x, top}, {x, top + ph}, m == 1 ? cv::Scalar(190, 190, 190) : grid, 1);
        }
        char s[32];
        std::snprintf(s, sizeof s, "1e%d", static_cast<int>(e));
        cv::putText(img, s, {px(std::pow(10, e)) - 18, top + ph + 22}, font, 0.5, text, 1, cv::LINE_AA);
    }
    for (double e = ly0; e <= ly1; ++e) {
        for (int m = 1; m < 10 && e + std::log10(m) <= ly1; ++m) {
            const int y = py(m * std::pow(10, e));
            cv::line(img, {left, y}, {left + pw, y}, m == 1 ? cv::Scalar(190, 190, 190) : grid, 1);
        }
        char s[32];
        std::snprintf(s, sizeof s, "1e%d", static_cast<int>(e));
        cv::putText(img, s, {left - 50, py(std::pow(10, e)) + 5}, font, 0.5, text, 1, cv::LINE_AA);
    }
    cv::rectangle(img, {left, top}, {left + pw, top + ph}, axis, 1);
    for (double g : plot.guides) {
        const int y = py(g);
        for (int x = left; x < left + pw; x += 12) cv::line(img, {x, y}, {std::min(x + 6, left + pw), y}, cv::Scalar(80, 80, 200), 1);
        char s[32];
        std::snprintf(s, sizeof s, "%g%%", 100 * g);
        cv::putText(img, s, {left + pw + 4, y + 4}, font, 0.4, cv::Scalar(80, 80, 200), 1, cv::LINE_AA);
    }
    // The Pareto front: the best error reached for at most that cost, as steps.
    std::vector<std::pair<double, double>> front = plot.front;
    std::sort(front.begin(), front.end());
    for (size_t k = 1; k < front.size(); ++k) {
        const cv::Point a(px(front[k - 1].first), py(front[k - 1].second)), b(px(front[k].first), py(front[k].second));
        cv::line(img, a, {b.x, a.y}, axis, 2, cv::LINE_AA);
        cv::line(img, {b.x, a.y}, b, axis, 2, cv::LINE_AA);
    }
    for (const PlotSeries& s : plot.series)
        for (const auto& [x, y] : s.points) marker(img, {px(x), py(y)}, s.marker, bgr(s.rgb));
    // Legend, titles.
    int ly = top + 10;
    for (const PlotSeries& s : plot.series) {
        marker(img, {left + pw + 60, ly}, s.marker, bgr(s.rgb));
        cv::putText(img, s.label, {left + pw + 72, ly + 5}, font, 0.45, text, 1, cv::LINE_AA);
        ly += 24;
    }
    cv::line(img, {left + pw + 52, ly}, {left + pw + 68, ly}, axis, 2);
    cv::putText(img, "Pareto front", {left + pw + 72, ly + 5}, font, 0.45, text, 1, cv::LINE_AA);
    cv::putText(img, plot.title, {left, top - 18}, font, 0.65, axis, 1, cv::LINE_AA);
    cv::putText(img, plot.xLabel, {left + pw / 2 - 150, H - 20}, font, 0.55, axis, 1, cv::LINE_AA);
    cv::Mat ylab(30, ph, CV_8UC3, cv::Scalar(255, 255, 255));
    cv::putText(ylab, plot.yLabel, {ph / 2 - 120, 20}, font, 0.55, axis, 1, cv::LINE_AA);
    cv::rotate(ylab, ylab, cv::ROTATE_90_COUNTERCLOCKWISE);
    ylab.copyTo(img(cv::Rect(5, top, 30, ph)));
    if (!cv::imwrite(file, img)) throw std::runtime_error(file + ": cannot be written");
}

}  // namespace cgarods::accuracy
