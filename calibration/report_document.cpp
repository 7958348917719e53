#include "calibration/report_document.hpp"

#include <fmt/format.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "common/error.hpp"

namespace shakedown::calibration {

namespace fs = std::filesystem;

namespace {

std::string markdown_cell(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '|')
      out += "\\|";
    else if (c == '\n')
      out += ' ';
    else
      out += c;
  }
  return out;
}

}  // namespace

std::string to_markdown(const Document& doc) {
  std::string md;
  for (const Block& b : doc.blocks) {
    switch (b.kind) {
      case Block::Kind::heading:
        md += std::string(b.level, '#') + " " + b.text + "\n\n";
        break;
      case Block::Kind::paragraph:
        md += b.emphasis ? "**" + b.text + "**\n\n" : b.text + "\n\n";
        break;
      case Block::Kind::code:
        // Appended piecewise: "literal" + std::string trips a false -Wrestrict in g++ 12.
        md += "```\n";
        md += b.text;
        md += b.text.ends_with('\n') ? "```\n\n" : "\n```\n\n";
        break;
      case Block::Kind::figure:
        md += "![" + b.text + "](" + b.image + ")\n\n*" + b.text + "*\n\n";
        break;
      case Block::Kind::table: {
        md += "|";
        for (const auto& h : b.header) md += fmt::format(" {} |", markdown_cell(h));
        md += "\n|";
        for (std::size_t i = 0; i < b.header.size(); ++i) md += "---|";
        md += "\n";
        for (const auto& row : b.rows) {
          md += "|";
          for (const auto& c : row) md += fmt::format(" {} |", markdown_cell(c));
          md += "\n";
        }
        md += "\n";
        std::string notes;
        for (std::size_t i = 0; i < b.notes.size() && i < b.rows.size(); ++i)
          if (!b.notes[i].empty())
            notes +=
                fmt::format("- {} — {}\n", b.rows[i].empty() ? "" : b.rows[i].front(), b.notes[i]);
        if (!notes.empty()) md += notes + "\n";
        break;
      }
    }
  }
  return md;
}

namespace {

std::string html_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

/// The SVG element of a gnuplot SVG file, without the XML prolog and DOCTYPE (which are not
/// allowed inside HTML); empty if the file is missing. gnuplot's "dynamic" SVG has a viewBox
/// but no size, so a browser would fit it to whatever holds it (a figure as wide as its
/// caption, the text shrunk to a size nobody reads): it gets its drawn size as width and
/// height, which the style sheet lets shrink to the page.
std::string inline_svg(const fs::path& file) {
  std::ifstream in(file);
  if (!in) return {};
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  const std::size_t start = text.find("<svg");
  if (start == std::string::npos) return {};
  std::string svg = text.substr(start);
  const std::size_t tag_end = svg.find('>');
  const std::size_t box = svg.find("viewBox=\"");
  double x = 0, y = 0, width = 0, height = 0;
  if (box != std::string::npos && box < tag_end && svg.find(" width=", 0) > tag_end &&
      std::sscanf(svg.c_str() + box + 9, "%lf %lf %lf %lf", &x, &y, &width, &height) == 4 &&
      width > 0 && height > 0)
    svg.insert(4, fmt::format(" width=\"{:g}\" height=\"{:g}\"", width, height));
  return svg;
}

}  // namespace

std::string write_report_file(const fs::path& dir, const std::string& name,
                              const std::string& text) {
  const fs::path path = dir / name;
  std::ofstream out(path);
  out << text;
  out.close();
  require(static_cast<bool>(out), fmt::format("cannot write {}: {}", path.string(),
                                              errno != 0 ? std::strerror(errno) : "write error"));
  return path.string();
}

std::string to_html(const Document& doc, const std::string& title, const fs::path& dir) {
  std::string h =
      "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>" +
      html_escape(title) +
      "</title>\n<style>\n"
      "body{font-family:Helvetica,Arial,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;"
      "color:#222}\n"
      // A table wider than the page scrolls on its own, not the page with it.
      "table{border-collapse:collapse;margin:0.5em 0 1.5em;display:block;overflow-x:auto;"
      "max-width:100%}\n"
      "th,td{border:1px solid #bbb;padding:0.25em 0.6em;text-align:right;font-size:0.9em}\n"
      "th{background:#eee}\ntd:first-child,th:first-child{text-align:left}\n"
      "table.text td,table.text th{text-align:left}\n"
      "td.word{white-space:nowrap}\n"
      // A row's sentence under it, read as a line of text, not as a number.
      "tr.noted td{border-bottom:none}\ntr.note div{width:0;min-width:100%}\n"
      "tr.note td{text-align:left;border-top:none;padding:0 0.6em 0.5em 1.6em;color:#444;"
      "font-size:0.85em}\n"
      "pre{background:#f6f6f6;padding:0.8em;overflow-x:auto}\n"
      "figure{display:inline-block;margin:0.5em;vertical-align:top}\n"
      "figure svg{max-width:100%;height:auto}\nfigcaption{font-size:0.85em;max-width:860px}\n"
      "p.answer{font-size:1.15em;background:#f3f7ff;border-left:4px solid #36c;padding:0.5em}\n"
      "</style>\n</head>\n<body>\n";
  for (const Block& b : doc.blocks) {
    switch (b.kind) {
      case Block::Kind::heading:
        h += fmt::format("<h{0}>{1}</h{0}>\n", b.level, html_escape(b.text));
        break;
      case Block::Kind::paragraph:
        h += b.emphasis ? "<p class=\"answer\"><strong>" + html_escape(b.text) + "</strong></p>\n"
                        : "<p>" + html_escape(b.text) + "</p>\n";
        break;
      case Block::Kind::code:
        h += "<pre>" + html_escape(b.text) + "</pre>\n";
        break;
      case Block::Kind::figure: {
        const std::string svg = inline_svg(dir / b.image);
        h += "<figure>\n" +
             (svg.empty() ? "<p>(plot " + html_escape(b.image) + " missing)</p>" : svg) +
             "\n<figcaption>" + html_escape(b.text) + "</figcaption>\n</figure>\n";
        break;
      }
      case Block::Kind::table: {
        h += b.sentences ? "<table class=\"text\">\n<tr>" : "<table>\n<tr>";
        for (const auto& c : b.header) h += "<th>" + html_escape(c) + "</th>";
        h += "</tr>\n";
        for (std::size_t i = 0; i < b.rows.size(); ++i) {
          const bool note = i < b.notes.size() && !b.notes[i].empty();
          h += note ? "<tr class=\"noted\">" : "<tr>";
          // A cell of one word (a number) is not broken, as a browser would at the '-' of
          // an exponent.
          for (const auto& c : b.rows[i])
            h += (c.find(' ') == std::string::npos ? "<td class=\"word\">" : "<td>") +
                 html_escape(c) + "</td>";
          h += "</tr>\n";
          // In a box of no width of its own, so the sentence takes the table's width and does
          // not widen it.
          if (note)
            h += fmt::format("<tr class=\"note\"><td colspan=\"{}\"><div>{}</div></td></tr>\n",
                             b.header.size(), html_escape(b.notes[i]));
        }
        h += "</table>\n";
        break;
      }
    }
  }
  return h + "</body>\n</html>\n";
}

}  // namespace shakedown::calibration
