#include "common/table.hpp"

#include "common/error.hpp"

namespace shakedown {

std::size_t Table::add_column(std::string name, std::string unit, std::string description) {
  require(rows() == 0,
          "table '" + name_ + "': column '" + name + "' added after rows were appended");
  require(!has_column(name), "table '" + name_ + "': duplicate column '" + name + "'");
  columns_.push_back(Column{std::move(name), std::move(unit), std::move(description), {}});
  return columns_.size() - 1;
}

void Table::append_row(const std::vector<double>& row) {
  require(row.size() == columns_.size(), "table '" + name_ + "': row of " +
                                             std::to_string(row.size()) + " values for " +
                                             std::to_string(columns_.size()) + " columns");
  for (std::size_t c = 0; c < row.size(); ++c) columns_[c].values.push_back(row[c]);
}

bool Table::has_column(const std::string& name) const {
  for (const auto& c : columns_)
    if (c.name == name) return true;
  return false;
}

std::size_t Table::index_of(const std::string& name) const {
  for (std::size_t c = 0; c < columns_.size(); ++c)
    if (columns_[c].name == name) return c;
  throw Error("table '" + name_ + "' has no column '" + name + "'");
}

}  // namespace shakedown
