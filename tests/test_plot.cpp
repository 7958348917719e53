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
