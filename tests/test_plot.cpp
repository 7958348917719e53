// Plots are drawn by gnuplot (installed by scripts/install-deps.sh): the SVG exists, holds
// the title, axis labels and legend entries, and a failed plot leaves no image behind.
#include <gtest/gtest.h>

#include <unistd.h>
#include <cstdlib>
#include <filesystem>
#include <fstream>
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
