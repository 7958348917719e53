#pragma once
/// @file
/// A small document model of the report (headings, paragraphs, tables, figures, code),
/// rendered both as Markdown and as self-contained HTML (SVGs inlined), so the two files
/// always say the same thing.

#include <filesystem>
#include <string>
#include <vector>

namespace shakedown::calibration {

struct Block {
  enum class Kind { heading, paragraph, table, figure, code } kind = Kind::paragraph;
  int level = 2;
  std::string text;  ///< heading / paragraph / code / figure caption
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::string image;       ///< figure: file name inside the report folder
  bool emphasis = false;   ///< paragraph: shown in bold (the answer)
  bool sentences = false;  ///< table: of sentences, left-aligned in HTML (else of numbers)
  /// table: a sentence per row (empty: none) read under it, left-aligned at full width: in
  /// HTML a row of its own spanning the table; in Markdown, whose tables cannot span, a list
  /// after the table, each item named by its row's first cell.
  std::vector<std::string> notes{};
};

struct Document {
  std::vector<Block> blocks;
  void heading(int level, std::string text) {
    blocks.push_back({Block::Kind::heading, level, std::move(text), {}, {}, {}, false});
  }
  void paragraph(std::string text, bool emphasis = false) {
    blocks.push_back({Block::Kind::paragraph, 0, std::move(text), {}, {}, {}, emphasis});
  }
  void table(std::vector<std::string> header, std::vector<std::vector<std::string>> rows) {
    blocks.push_back({Block::Kind::table, 0, {}, std::move(header), std::move(rows), {}, false});
  }
  /// A table of numbers with a sentence under each row (`notes`, one per row).
  void table(std::vector<std::string> header, std::vector<std::vector<std::string>> rows,
             std::vector<std::string> notes) {
    table(std::move(header), std::move(rows));
    blocks.back().notes = std::move(notes);
  }
  /// A table whose cells are sentences (reasons, notes), left-aligned.
  void text_table(std::vector<std::string> header, std::vector<std::vector<std::string>> rows) {
    blocks.push_back(
        {Block::Kind::table, 0, {}, std::move(header), std::move(rows), {}, false, true});
  }
  void figure(std::string image, std::string caption) {
    blocks.push_back({Block::Kind::figure, 0, std::move(caption), {}, {}, std::move(image), false});
  }
  void code(std::string text) {
    blocks.push_back({Block::Kind::code, 0, std::move(text), {}, {}, {}, false});
  }
};

/// Markdown; figures as image links.
std::string to_markdown(const Document& doc);
/// One HTML file; each figure's SVG (read from `dir`) inlined.
std::string to_html(const Document& doc, const std::string& title,
                    const std::filesystem::path& dir);

/// Writes `text` as `<dir>/<name>` (a file of a report folder being staged) and returns its
/// path; an Error names the file and why it could not be written.
std::string write_report_file(const std::filesystem::path& dir, const std::string& name,
                              const std::string& text);

}  // namespace shakedown::calibration
