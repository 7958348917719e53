// Plots are drawn by gnuplot (installed by scripts/install-deps.sh): the SVG exists, holds
// the title, axis labels and legend entries, and a failed plot leaves no image behind.
#include <gtest/gtest.h>

#include <unistd.h>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "common/plot.hpp"

namespace fs = std::filesystem;
using namespace shakedown;

TEST(Plot, SvgHoldsTitleLabelsAndLegend) {
  const fs::path dir = fs::temp_directory_path() / ("shakedown_plot_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  plot::Figure f;
  f.title = "error against run time";
  f.x_label = "run time [s]";
  f.y_label = "relative error [1]";
  f.log_x = f.log_y = true;
  f.series.push_back({"cvode-bdf", {1e-3, 2e-3, 4e-3}, {1e-2, 1e-5, 1e-8}, "linespoints", false});
  // Non-positive values on a log axis are skipped, not an error.
  f.series.push_back({"with gaps", {1e-3, 0.0, 4e-3}, {1e-3, 1e-4, -1.0}, "points", true});
  std::string why;
  const fs::path image = dir / "f.svg";
  ASSERT_TRUE(plot::render(f, image.string(), &why)) << why;
  std::stringstream svg;
  svg << std::ifstream(image).rdbuf();
  for (const char* text :
       {"error against run time", "run time [s]", "relative error [1]", "cvode-bdf", "with gaps"})
    EXPECT_NE(svg.str().find(text), std::string::npos) << text;
  EXPECT_TRUE(fs::exists(dir / "f.svg.gp"));
  EXPECT_FALSE(fs::exists(dir / "f.svg.partial"));
  // The script kept beside the image redraws it by its own name in whatever folder it is
  // now (report folders are written under <folder>.partial and moved into place).
  const fs::path moved = dir.string() + "_moved";
  fs::remove_all(moved);
  fs::rename(dir, moved);
  fs::remove(moved / "f.svg");
  ASSERT_EQ(std::system(("cd " + moved.string() + " && gnuplot f.svg.gp 2>/dev/null").c_str()), 0);
  EXPECT_TRUE(fs::exists(moved / "f.svg"));
  fs::rename(moved, dir);
  // Nothing finite to draw: no image, a reason.
  plot::Figure empty = f;
  empty.series = {{"nothing", {0.0}, {-1.0}, "points", false}};
  EXPECT_FALSE(plot::render(empty, (dir / "g.svg").string(), &why));
  EXPECT_NE(why.find("no finite points"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir / "g.svg"));
  EXPECT_FALSE(plot::render(f, (dir / "f.pdf").string(), &why));
  fs::remove_all(dir);
}

TEST(Plot, BandsAndErrorBarsAreDrawnWithTheirKeyEntries) {
  const fs::path dir =
      fs::temp_directory_path() / ("shakedown_plot_bands_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  plot::Figure f;
  f.title = "rate against amplitude";
  f.x_label = "amplitude [1]";
  f.y_label = "rate [1 per cycle]";
  f.log_x = f.log_y = true;
  // The lower end of the middle bar is ≤ 0: on a log axis it is drawn at the point.
  f.error_bars.push_back({"ensemble mean",
                          {0.01, 0.1, 1.0},
                          {1e-6, 1e-5, 1e-3},
                          {5e-7, -1.0, 5e-4},
                          {2e-6, 3e-5, 2e-3}});
  // A second set in a colour of its own; the first takes gnuplot's next one.
  f.error_bars.push_back({"coloured", {0.02}, {2e-6}, {1e-6}, {3e-6}, "#c62828"});
  f.bands = {{0.01, 0.1, "DEM interval A", "#88aadd"},
             {0.5, std::numeric_limits<double>::infinity(), "DEM interval B (open)", "#dd8888"}};
  std::string why;
  const fs::path image = dir / "b.svg";
  ASSERT_TRUE(plot::render(f, image.string(), &why)) << why;
  std::stringstream svg, gp;
  svg << std::ifstream(image).rdbuf();
  gp << std::ifstream(image.string() + ".gp").rdbuf();
  for (const char* text : {"ensemble mean", "DEM interval A", "DEM interval B (open)"})
    EXPECT_NE(svg.str().find(text), std::string::npos) << text;
  EXPECT_NE(gp.str().find("with yerrorbars"), std::string::npos);
  EXPECT_NE(gp.str().find("lw 2 lc rgb \"#c62828\" title \"coloured\""), std::string::npos)
      << gp.str();
  EXPECT_NE(gp.str().find("lw 2 title \"ensemble mean\""), std::string::npos);
  EXPECT_NE(gp.str().find("to graph 1, graph 1"), std::string::npos);  // the open band
  EXPECT_NE(gp.str().find("0.1 1e-05 1e-05 3e-05"), std::string::npos) << gp.str();
  fs::remove_all(dir);
}

// gnuplot is run without a shell: a folder name with quotes and spaces is just a name.
TEST(Plot, AnOutputPathWithQuotesAndSpacesWorks) {
  const fs::path dir =
      fs::temp_directory_path() / ("shakedown_plot_it's \"quoted\" " + std::to_string(::getpid()));
  fs::create_directories(dir);
  plot::Figure f;
  f.title = "t";
  f.x_label = "x [1]";
  f.y_label = "y [1]";
  f.series.push_back({"s", {0.0, 1.0}, {0.0, 1.0}, "lines", false});
  std::string why;
  EXPECT_TRUE(plot::render(f, (dir / "a'b.svg").string(), &why)) << why;
  EXPECT_TRUE(fs::is_regular_file(dir / "a'b.svg"));
  EXPECT_FALSE(fs::exists(dir / "a'b.svg.log"));
  fs::remove_all(dir);
}

// Lanes (bands over part of the height), arrows, fixed ranges, category tics and series
// without a key entry reach the script as gnuplot draws them: a lane's fraction of the
// height, an open end at the frame's edge, an arrow's head or none, one key entry per label.
TEST(Plot, LanesArrowsRangesAndCategoryTics) {
  const fs::path dir =
      fs::temp_directory_path() / ("shakedown_plot_lanes_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  plot::Figure f;
  f.title = "regimes";
  f.x_label = "amplitude [1]";
  f.y_label = "regime";
  f.log_x = true;
  f.x_min = 1e-3;
  f.x_max = 1.0;
  f.y_min = -0.5;
  f.y_max = 1.5;
  f.y_tics = {{0.0, "below_onset"}, {1.0, "beyond"}};
  f.series.push_back({"runs", {0.01, 0.1}, {0.0, 1.0}, "points", false, "#3366cc", 1.0});
  f.series.push_back({"", {0.02, 0.2}, {0.0, 1.0}, "points", false, "#3366cc", 1.0});
  const double inf = std::numeric_limits<double>::infinity();
  f.bands = {{0.03, 0.06, "interval", "#ddaa33", 0.4, 0.6, 0.5},
             {0.0, 0.01, "upper bound", "#66bb66", 0.1, 0.2, 0.2},
             {0.5, inf, "", "#dd5555", 0.8, 0.9, 0.2}};
  f.arrows = {{0.045, 0.045, 0.4, 0.6, "black", false, 3.0},
              {0.5, inf, 0.85, 0.85, "#c62828", true, 2.0}};
  std::string why;
  const fs::path image = dir / "lanes.svg";
  ASSERT_TRUE(plot::render(f, image.string(), &why)) << why;
  std::stringstream svg, gp;
  svg << std::ifstream(image).rdbuf();
  gp << std::ifstream(image.string() + ".gp").rdbuf();
  const std::string script = gp.str();
  for (const char* text :
       {"set xrange [0.001:1]", "set yrange [-0.5:1.5]",
        "set ytics noenhanced (\"below_onset\" 0, \"beyond\" 1)",
        "rect from first 0.03, graph 0.4 to first 0.06, graph 0.6",
        "rect from graph 0, graph 0.1 to first 0.01, graph 0.2",  // ≤ 0 on a log axis: the edge
        "rect from first 0.5, graph 0.8 to graph 1, graph 0.9",
        "from first 0.045, graph 0.4 to first 0.045, graph 0.6 nohead",
        "from first 0.5, graph 0.85 to graph 1, graph 0.85 head", "lc rgb \"#3366cc\"", "notitle"})
    EXPECT_NE(script.find(text), std::string::npos) << text << "\n" << script;
  // Keyed: the labelled series and the two labelled bands; the band without a label is not.
  EXPECT_NE(script.find("keyentry with boxes fc rgb \"#ddaa33\""), std::string::npos);
  EXPECT_EQ(script.find("keyentry with boxes fc rgb \"#dd5555\""), std::string::npos);
  EXPECT_NE(script.find("set bmargin 7"), std::string::npos);  // 3 entries + 4 lines
  // The category names are drawn as text, not interpreted (no subscript from '_').
  EXPECT_NE(svg.str().find("below_onset"), std::string::npos);
  fs::remove_all(dir);
}
