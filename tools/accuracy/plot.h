// Log-log scatter plots as PNG (OpenCV drawing): error against run time, one marker shape and
// colour per series, the Pareto front as a line, horizontal guides at given error levels.
#pragma once

#include <array>
#include <string>
#include <utility>
#include <vector>

namespace cgarods::accuracy {

struct PlotSeries {
    std::string label;
    std::array<int, 3> rgb;
    enum class Marker { Circle, Square, Triangle, Cross, Diamond } marker = Marker::Circle;
    std::vector<std::pair<double, double>> points;  // (x, y), both > 0
};

struct LogLogPlot {
    std::string title, xLabel, yLabel;
    std::vector<PlotSeries> series;
    std::vector<std::pair<double, double>> front;  // drawn as a black step line, in x order
    std::vector<double> guides;                    // dashed horizontal lines at these y
    int width = 1000, height = 700;
};

/// Writes the plot; throws std::runtime_error naming the file if it cannot be written.
void writePlot(const std::string& file, const LogLogPlot& plot);

}  // namespace cgarods::accuracy
