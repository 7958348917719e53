#pragma once
/// @file
/// Line plots a person can look at, drawn by gnuplot (Debian's gnuplot-nox, installed by
/// scripts/install-deps.sh) into SVG or PNG. No Python. The gnuplot script is kept beside
/// the image (`<image>.gp`, data inline) so a figure can be restyled by hand.

#include <cmath>
#include <string>
#include <vector>

namespace shakedown::plot {

/// One curve. Points with a non-finite coordinate (or ≤ 0 on a log axis) are skipped.
struct Series {
  std::string label;  ///< its key entry; empty: none (one entry for a family of curves)
  std::vector<double> x, y;
  std::string style = "linespoints";  ///< gnuplot "with" style: lines, points, linespoints
  bool dashed = false;
  std::string color{};      ///< any gnuplot colour ("#3366cc"); empty: gnuplot's next one
  double line_width = 2.0;  ///< [points]
};

/// Points with a vertical bar from y_low to y_high at each (an ensemble's mean and range,
/// say). Bar ends a log axis cannot show are drawn at the point.
struct ErrorBars {
  std::string label;
  std::vector<double> x, y, y_low, y_high;  ///< equal sizes
  std::string color{};                      ///< any gnuplot colour; empty: gnuplot's next one
};

/// A shaded vertical strip x_low < x < x_high (an interval of x), with its own key entry
/// (none if `label` is empty). x_high = ∞ runs to the right edge; x_low = −∞, or ≤ 0 on a
/// log axis, from the left edge (a half-open interval, a bound).
struct Band {
  double x_low = 0.0, x_high = 0.0;
  std::string label;
  std::string color = "#88aadd";  ///< any gnuplot colour
  /// Its vertical extent as fractions of the plot's height (0 the bottom, 1 the top): the
  /// whole height by default, a lane of it to set intervals one above the other.
  double bottom = 0.0, top = 1.0;
  double opacity = 0.18;  ///< of the fill, in (0, 1]
};

/// A straight line from (x_from, y_from) to (x_to, y_to), with an arrow head at its end if
/// `head`; x in the axis' coordinates (+∞ is the right edge; −∞, or ≤ 0 on a log axis, the
/// left edge), y as fractions of the plot's height like Band's. Drawn in front of the data,
/// without a key entry (the band it marks carries one).
struct Arrow {
  double x_from = 0.0, x_to = 0.0;
  double y_from = 0.0, y_to = 1.0;
  std::string color = "black";
  bool head = true;
  double line_width = 2.0;  ///< [points]
  bool dashed = false;
};

/// A tic mark of an axis with a text instead of a number (categories on an axis).
struct Tic {
  double at = 0.0;
  std::string text;
};

struct Figure {
  std::string title;
  std::string x_label, y_label;  ///< include the unit, e.g. "run time [s]"
  bool log_x = false, log_y = false;
  std::vector<Series> series;
  std::vector<ErrorBars> error_bars;  ///< drawn after the series
  std::vector<Band> bands;            ///< drawn behind the series
  std::vector<Arrow> arrows;          ///< drawn in front of the series
  /// The axes' ranges; NaN: from the data (gnuplot's autoscale).
  double x_min = NAN, x_max = NAN, y_min = NAN, y_max = NAN;
  std::vector<Tic> y_tics;        ///< labelled tics replacing the numbers of the y axis
  int width = 800, height = 560;  ///< pixels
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
