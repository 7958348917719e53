#pragma once
/// @file
/// Line plots a person can look at, drawn by gnuplot (Debian's gnuplot-nox, installed by
/// scripts/install-deps.sh) into SVG or PNG. No Python. The gnuplot script is kept beside
/// the image (`<image>.gp`, data inline) so a figure can be restyled by hand.

#include <string>
#include <vector>

namespace shakedown::plot {

/// One curve. Points with a non-finite coordinate (or ≤ 0 on a log axis) are skipped.
struct Series {
  std::string label;
  std::vector<double> x, y;
  std::string style = "linespoints";  ///< gnuplot "with" style: lines, points, linespoints
  bool dashed = false;
};

struct Figure {
  std::string title;
  std::string x_label, y_label;  ///< include the unit, e.g. "run time [s]"
  bool log_x = false, log_y = false;
  std::vector<Series> series;
  int width = 800, height = 560;  ///< pixels
};

/// Writes the figure to `image_path` (".svg" or ".png") and its script to
/// `image_path + ".gp"`. Returns false with `why` set if gnuplot is missing or fails
/// (callers warn and carry on: a plot is never the only copy of a result). The image is
/// written to `<image>.partial` first and renamed when gnuplot succeeded.
bool render(const Figure& figure, const std::string& image_path, std::string* why);

}  // namespace shakedown::plot
