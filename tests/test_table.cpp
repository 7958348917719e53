#include "common/table.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "common/error.hpp"

namespace {

using shakedown::Error;
using shakedown::Table;

/// The message of the shakedown::Error that `action` throws (a test failure if none).
template <class Action>
std::string error_message(Action&& action) {
  try {
    action();
  } catch (const Error& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected shakedown::Error, nothing was thrown";
  return {};
}

Table two_column_table() {
  Table table("history", "a cyclic shear history");
  table.add_column("time", "s", "simulation time");
  table.add_column("gamma", "1", "engineering shear strain, positive = top moves +x");
  return table;
}

TEST(Table, AddColumnReturnsIndicesInOrder) {
  Table table("history");
  EXPECT_EQ(table.add_column("time", "s", ""), 0u);
  EXPECT_EQ(table.add_column("gamma", "1", ""), 1u);
  EXPECT_EQ(table.add_column("tau", "Pa", ""), 2u);
  EXPECT_EQ(table.index_of("gamma"), 1u);
  EXPECT_TRUE(table.has_column("tau"));
  EXPECT_FALSE(table.has_column("sigma"));
}

TEST(Table, AppendRowFillsColumnsInOrder) {
  Table table = two_column_table();
  table.append_row({0.0, 0.25});
  table.append_row({1.5, -0.125});
  EXPECT_EQ(table.rows(), 2u);
  EXPECT_EQ(table.values("time"), (std::vector<double>{0.0, 1.5}));
  EXPECT_EQ(table.values("gamma"), (std::vector<double>{0.25, -0.125}));
  EXPECT_EQ(table.column("gamma").unit, "1");
}

TEST(Table, AppendRowOfWrongSizeThrowsAndLeavesTableUnchanged) {
  Table table = two_column_table();
  table.append_row({0.0, 0.25});
  const std::string too_short = error_message([&] { table.append_row({1.0}); });
  EXPECT_NE(too_short.find("history"), std::string::npos) << too_short;
  EXPECT_NE(too_short.find("1 values for 2 columns"), std::string::npos) << too_short;
  const std::string too_long = error_message([&] { table.append_row({1.0, 2.0, 3.0}); });
  EXPECT_NE(too_long.find("3 values for 2 columns"), std::string::npos) << too_long;
  EXPECT_EQ(table.rows(), 1u);
  EXPECT_EQ(table.values("time").size(), table.values("gamma").size());
}

TEST(Table, DuplicateColumnThrowsNamingIt) {
  Table table = two_column_table();
  const std::string message = error_message([&] { table.add_column("gamma", "1", "again"); });
  EXPECT_NE(message.find("duplicate column 'gamma'"), std::string::npos) << message;
  EXPECT_EQ(table.columns().size(), 2u);
}

TEST(Table, ColumnAfterRowsThrows) {
  Table table = two_column_table();
  table.append_row({0.0, 0.0});
  const std::string message = error_message([&] { table.add_column("tau", "Pa", ""); });
  EXPECT_NE(message.find("'tau'"), std::string::npos) << message;
}

TEST(Table, IndexOfUnknownColumnThrowsNamingColumnAndTable) {
  const Table table = two_column_table();
  const std::string message = error_message([&] { (void)table.index_of("sigma_yy"); });
  EXPECT_NE(message.find("sigma_yy"), std::string::npos) << message;
  EXPECT_NE(message.find("history"), std::string::npos) << message;
  EXPECT_THROW((void)table.values("sigma_yy"), Error);
}

}  // namespace
