#include "common/plot.hpp"

#include <fmt/format.h>

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>
#include <algorithm>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <string_view>

#include "common/error.hpp"
#include "common/hdf5_io.hpp"

extern char** environ;

namespace shakedown::plot {

namespace {

std::string quoted(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

/// Runs gnuplot on `script` (its standard input) with its output and messages going to the
/// file `log`; no shell is involved, so no file name needs quoting. Returns the wait status
/// (127 << 8: gnuplot not found), or −1 if it could not be started.
int run_gnuplot(const std::string& script, const std::string& log) {
  int in[2];
  if (::pipe(in) != 0) return -1;
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, in[0], STDIN_FILENO);
  posix_spawn_file_actions_addclose(&actions, in[1]);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  char arg0[] = "gnuplot";
  char* argv[] = {arg0, nullptr};
  pid_t pid = 0;
  const int spawned = ::posix_spawnp(&pid, "gnuplot", &actions, nullptr, argv, environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(in[0]);
  if (spawned != 0) {
    ::close(in[1]);
    return spawned == ENOENT ? 127 << 8 : -1;
  }
  // A gnuplot that exits early closes the pipe: ignore SIGPIPE for this write.
  struct sigaction ignore {
  }, previous{};
  ignore.sa_handler = SIG_IGN;
  ::sigaction(SIGPIPE, &ignore, &previous);
  std::size_t written = 0;
  while (written < script.size()) {
    const ssize_t n = ::write(in[1], script.data() + written, script.size() - written);
    if (n <= 0) {
      if (n < 0 && errno == EINTR) continue;
      break;
    }
    written += static_cast<std::size_t>(n);
  }
  ::close(in[1]);
  ::sigaction(SIGPIPE, &previous, nullptr);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0)
    if (errno != EINTR) return -1;
  return status;
}

/// Whether `path` holds a whole image: an SVG that ends with its closing tag, a PNG that
/// ends with its IEND chunk.
bool image_is_complete(const std::string& path, bool svg) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) return false;
  const std::streamoff size = in.tellg();
  const std::streamoff tail = std::min<std::streamoff>(size, 64);
  if (tail <= 0) return false;
  std::string end(static_cast<std::size_t>(tail), '\0');
  in.seekg(size - tail);
  if (!in.read(end.data(), tail)) return false;
  if (svg) {
    const std::size_t close = end.rfind("</svg>");
    return close != std::string::npos &&
           end.find_first_not_of(" \t\r\n", close + 6) == std::string::npos;
  }
  return end.size() >= 12 && end.compare(end.size() - 8, 4, "IEND") == 0;
}

}  // namespace

bool render(const Figure& f, const std::string& image_path, std::string* why) {
  namespace fs = std::filesystem;
  const std::string ext = fs::path(image_path).extension().string();
  const bool svg = ext == ".svg";
  if (!svg && ext != ".png") {
    if (why) *why = "plot file " + image_path + " must end in .svg or .png";
    return false;
  }
  const std::string partial = image_path + ".partial";
  std::string script;
  script += svg ? fmt::format(
                      "set terminal svg size {},{} dynamic enhanced font 'Helvetica,14' "
                      "background rgb 'white'\n",
                      f.width, f.height)
                : fmt::format("set terminal pngcairo size {},{} enhanced font 'Helvetica,12'\n",
                              f.width, f.height);
  // The output line differs between the script kept beside the image (the image's own
  // name, so it works where the folder is moved) and the one run now (the .partial).
  const std::size_t output_line = script.size();
  script += "set encoding utf8\nset grid\n";
  script += fmt::format("set title {} noenhanced\n", quoted(f.title));
  script += fmt::format("set xlabel {} noenhanced\nset ylabel {} noenhanced\n", quoted(f.x_label),
                        quoted(f.y_label));
  if (f.log_x) script += "set logscale x\nset format x '10^{%L}'\n";
  if (f.log_y) script += "set logscale y\nset format y '10^{%L}'\n";
  const auto range = [](double lo, double hi) {
    const auto end = [](double v) { return std::isfinite(v) ? fmt::format("{:.10g}", v) : "*"; };
    return fmt::format("[{}:{}]", end(lo), end(hi));
  };
  if (std::isfinite(f.x_min) || std::isfinite(f.x_max))
    script += "set xrange " + range(f.x_min, f.x_max) + "\n";
  if (std::isfinite(f.y_min) || std::isfinite(f.y_max))
    script += "set yrange " + range(f.y_min, f.y_max) + "\n";
  if (!f.y_tics.empty()) {
    std::string tics;
    for (const Tic& t : f.y_tics)
      tics += fmt::format("{}{} {:.10g}", tics.empty() ? "" : ", ", quoted(t.text), t.at);
    script += "set ytics noenhanced (" + tics + ")\n";
  }
  // An x coordinate: the axis' value, or an edge of the plot for ±∞ (and ≤ 0 on a log axis).
  const auto x_at = [&](double x) {
    if (x == std::numeric_limits<double>::infinity()) return std::string("graph 1");
    if (x == -std::numeric_limits<double>::infinity() || (f.log_x && x <= 0))
      return std::string("graph 0");
    return fmt::format("first {:.10g}", x);
  };
  const auto fraction = [](double y) { return std::clamp(std::isfinite(y) ? y : 0.0, 0.0, 1.0); };
  int block = 0;
  std::size_t labelled = 0;  // key entries
  std::string plots, keys;
  for (std::size_t b = 0; b < f.bands.size(); ++b) {
    const Band& band = f.bands[b];
    const bool open_left =
        band.x_low == -std::numeric_limits<double>::infinity() || (f.log_x && band.x_low <= 0);
    if (!(std::isfinite(band.x_low) || open_left) || std::isnan(band.x_high) ||
        !(band.x_high > band.x_low) || !(band.top > band.bottom))
      continue;
    const double opacity = std::clamp(std::isfinite(band.opacity) ? band.opacity : 0.18, 0.02, 1.0);
    script += fmt::format(
        "set object {} rect from {}, graph {:.6g} to {}, graph {:.6g} behind fc rgb {} "
        "fs transparent solid {:.3g} noborder\n",
        b + 1, x_at(band.x_low), fraction(band.bottom), x_at(band.x_high), fraction(band.top),
        quoted(band.color), opacity);
    if (band.label.empty()) continue;
    keys += fmt::format(
        ", \\\n     keyentry with boxes fc rgb {} fs transparent solid {:.3g} "
        "noborder title {} noenhanced",
        quoted(band.color), std::max(0.35, opacity), quoted(band.label));
    ++labelled;
  }
  for (std::size_t a = 0; a < f.arrows.size(); ++a) {
    const Arrow& arrow = f.arrows[a];
    if (std::isnan(arrow.x_from) || std::isnan(arrow.x_to)) continue;
    script += fmt::format(
        "set arrow {} from {}, graph {:.6g} to {}, graph {:.6g} {} lc rgb {} lw "
        "{:.3g}{} front\n",
        a + 1, x_at(arrow.x_from), fraction(arrow.y_from), x_at(arrow.x_to), fraction(arrow.y_to),
        arrow.head ? "head filled size graph 0.025,25" : "nohead", quoted(arrow.color),
        arrow.line_width, arrow.dashed ? " dt 2" : "");
  }
  const auto next = [&] { return plots.empty() ? "plot " : ", \\\n     "; };
  for (const Series& s : f.series) {
    std::string data = fmt::format("$d{} << EOD\n", block);
    std::size_t points = 0;
    for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      const double x = s.x[i], y = s.y[i];
      if (!std::isfinite(x) || !std::isfinite(y) || (f.log_x && x <= 0) || (f.log_y && y <= 0))
        continue;
      data += fmt::format("{:.10g} {:.10g}\n", x, y);
      ++points;
    }
    data += "EOD\n";
    if (points == 0) continue;
    script += data;
    plots += fmt::format(
        "{}$d{} using 1:2 with {} lw {:.3g}{}{} {}", next(), block, s.style, s.line_width,
        s.dashed ? " dt 2" : "", s.color.empty() ? std::string() : " lc rgb " + quoted(s.color),
        s.label.empty() ? std::string("notitle") : "title " + quoted(s.label) + " noenhanced");
    labelled += s.label.empty() ? 0 : 1;
    ++block;
  }
  for (const ErrorBars& s : f.error_bars) {
    std::string data = fmt::format("$d{} << EOD\n", block);
    std::size_t points = 0;
    const std::size_t n = std::min({s.x.size(), s.y.size(), s.y_low.size(), s.y_high.size()});
    for (std::size_t i = 0; i < n; ++i) {
      const double x = s.x[i], y = s.y[i];
      if (!std::isfinite(x) || !std::isfinite(y) || (f.log_x && x <= 0) || (f.log_y && y <= 0))
        continue;
      const auto end = [&](double v) { return std::isfinite(v) && (!f.log_y || v > 0) ? v : y; };
      data +=
          fmt::format("{:.10g} {:.10g} {:.10g} {:.10g}\n", x, y, end(s.y_low[i]), end(s.y_high[i]));
      ++points;
    }
    data += "EOD\n";
    if (points == 0) continue;
    script += data;
    plots += fmt::format(
        "{}$d{} using 1:2:3:4 with yerrorbars pt 7 ps 1.3 lw 2{} title {} noenhanced", next(),
        block, s.color.empty() ? std::string() : " lc rgb " + quoted(s.color), quoted(s.label));
    ++labelled;
    ++block;
  }
  if (!plots.empty()) plots += keys;
  // The key goes in one column at the bottom, in a margin sized to hold it below the tick
  // labels and the x label ("set key below" lets a tall key cover the x label).
  script += labelled == 0 ? std::string("unset key\n")
                          : fmt::format(
                                "set key at screen 0.5, screen 0.01 center bottom box maxcols "
                                "1\nset bmargin {}\n",
                                labelled + 4);
  if (plots.empty()) {
    if (why) *why = "no finite points to plot in " + image_path;
    return false;
  }
  script += plots + "\nunset output\n";
  {
    const std::string name = fs::path(image_path).filename().string();
    std::string gp = "# " + f.title + " -- run in this folder with: gnuplot " + name +
                     ".gp (writes " + name + ")\n";
    gp += std::string_view(script).substr(0, output_line);
    gp += fmt::format("set output {}\n", quoted(name));
    gp += std::string_view(script).substr(output_line);
    io::write_text_file(image_path + ".gp", gp);  // checked: a full disk is an error
  }
  script.insert(output_line, fmt::format("set output {}\n", quoted(partial)));
  // gnuplot's messages go to a log beside the image, not to the program's output; the
  // log is kept only when gnuplot failed (its last line becomes the reason).
  const std::string log = image_path + ".log";
  const int status = run_gnuplot(script, log);
  if (status == -1) {
    if (why) *why = "cannot start gnuplot (install gnuplot-nox: scripts/install-deps.sh)";
    return false;
  }
  std::error_code ec;
  if (status == 127 * 256) {
    fs::remove(partial, ec);
    fs::remove(log, ec);
    if (why) *why = "gnuplot is not installed (scripts/install-deps.sh installs gnuplot-nox)";
    return false;
  }
  // gnuplot exits 0 when it could not write all of the image (a full disk, `ulimit -f`):
  // the image must also end as its format ends.
  const bool complete = status == 0 && image_is_complete(partial, svg);
  if (!complete) {
    fs::remove(partial, ec);
    std::string last;
    {
      std::ifstream in(log);
      for (std::string line; std::getline(in, line);)
        if (!line.empty()) last = line;
    }
    throw Error(fmt::format("{}: gnuplot {} ({}.gp){}; nothing was written to {}", image_path,
                            status == 0 ? "wrote an incomplete image (is the disk full?)"
                                        : fmt::format("failed (wait status {})", status),
                            image_path, last.empty() ? "" : ": " + last + " (log: " + log + ")",
                            image_path));
  }
  fs::remove(log, ec);
  fs::rename(partial, image_path, ec);
  if (ec)
    throw Error(fmt::format("{}: cannot rename {} to it: {}", image_path, partial, ec.message()));
  return true;
}

}  // namespace shakedown::plot
