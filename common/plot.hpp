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

/// Points with a vertical bar from y_low to y_high at each (an ensemble's mean and range,
/// say). Bar ends a log axis cannot show are drawn at the point.
struct ErrorBars {
  std::string label;
  std::vector<double> x, y, y_low, y_high;  ///< equal sizes
};

/// A shaded vertical strip x_low < x < x_high over the whole height (an interval of x), with
/// its own key entry. x_high = ∞ runs to the right edge.
struct Band {
  double x_low = 0.0, x_high = 0.0;
  std::string label;
  std::string color = "#88aadd";  ///< any gnuplot colour
};

struct Figure {
  std::string title;
  std::string x_label, y_label;  ///< include the unit, e.g. "run time [s]"
  bool log_x = false, log_y = false;
  std::vector<Series> series;
  std::vector<ErrorBars> error_bars;  ///< drawn after the series
  std::vector<Band> bands;            ///< drawn behind the series
  int width = 800, height = 560;      ///< pixels
};

/// Writes the figure to `image_path` (".svg" or ".png") and its script to
/// `image_path + ".gp"`. Returns false with `why` set if there is nothing to draw (no
/// finite point, another extension) or gnuplot is not installed: callers warn and carry on,
/// a plot is never the only copy of a result. A failure to write is an Error naming the
/// file: the script's write, gnuplot's exit status, an image that does not end as its
/// format ends (gnuplot exits 0 on a full disk), the rename. The image is written to
/// `<image>.partial` first and renamed when it is complete.
bool render(const Figure& figure, const std::string& image_path, std::string* why);

}  // namespace shakedown::plot
