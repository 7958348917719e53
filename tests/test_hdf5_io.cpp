#include "common/hdf5_io.hpp"

#include <H5Cpp.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "common/error.hpp"
#include "common/output.hpp"

namespace {

namespace fs = std::filesystem;
using shakedown::Error;
using shakedown::Table;
using shakedown::io::H5Reader;
using shakedown::io::H5Writer;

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

std::uint64_t bits(double value) {
  return std::bit_cast<std::uint64_t>(value);
}

/// Compares doubles by bit pattern, so -0.0 ≠ 0.0 and NaN payloads count.
void expect_bitwise_equal(const std::vector<double>& actual, const std::vector<double>& expected) {
  ASSERT_EQ(actual.size(), expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i)
    EXPECT_EQ(bits(actual[i]), bits(expected[i]))
        << "element " << i << ": " << actual[i] << " vs " << expected[i];
}

/// Values that a lossy path (text, float32, a fast-math conversion) would not keep.
std::vector<double> awkward_values() {
  return {1.0 / 3.0,
          -0.0,
          std::numeric_limits<double>::denorm_min(),
          std::numeric_limits<double>::quiet_NaN(),
          std::numeric_limits<double>::max(),
          std::numeric_limits<double>::lowest(),
          std::numeric_limits<double>::infinity(),
          0.1};
}

Table history_table() {
  Table table("history", "cyclic shear history, one row per output step");
  // Deliberately not in alphabetical order, so a reader sorting names would be caught.
  table.add_column("time", "s", "simulation time");
  table.add_column("gamma", "1", "engineering shear strain \u03b3, positive = top moves +x");
  table.add_column("alpha", "rad", "wall rotation");
  const auto awkward = awkward_values();
  for (std::size_t i = 0; i < awkward.size(); ++i)
    table.append_row({0.5 * static_cast<double>(i), awkward[i], -awkward[i]});
  return table;
}

/// A fresh folder under the system temp folder, removed after each test.
class Hdf5IoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = (fs::temp_directory_path() / "shakedown_test_hdf5_io_XXXXXX").string();
    ASSERT_NE(::mkdtemp(pattern.data()), nullptr) << "cannot create a temp folder";
    folder_ = pattern;
  }
  void TearDown() override {
    std::error_code ignored;
    fs::remove_all(folder_, ignored);
  }
  [[nodiscard]] std::string file(const std::string& name) const {
    return (folder_ / name).string();
  }

  fs::path folder_;
};

TEST_F(Hdf5IoTest, RoundTripIsBitwiseExact) {
  const std::string path = file("run.h5");
  const Table history = history_table();
  const std::vector<double> positions = {0.0, -0.0, 1.5e-300, 2.0, 3.0, -4.25};  // 3 × 2
  const std::vector<double> radii = {1e-3, std::numeric_limits<double>::denorm_min()};
  const std::vector<std::int64_t> ids = {0, -1, std::numeric_limits<std::int64_t>::max(),
                                         std::numeric_limits<std::int64_t>::min()};
  const std::string scene = "[dem]\nseed = 42\nname = \"shear \u03b3\"\n";
  {
    H5Writer writer(path);
    writer.write_table("/history", history);
    writer.write_attributes("/", {{"title", std::string("shakedown test \u00b5m")},
                                  {"dt", 1.0 / 3.0},
                                  {"seed", std::int64_t{-9'007'199'254'740'993}}});
    writer.write_attributes("/meta/run", {{"complete", std::int64_t{1}}, {"status", "ok"}});
    writer.write_text("/meta", "scene", scene, "resolved scene (TOML)");
    writer.write_array("/packing", "position", positions, 3, 2, "d", "particle centres (x, y)");
    writer.write_array("/packing", "radius", radii, 2, 1, "d", "particle radii");
    writer.write_indices("/packing", "id", ids, "particle ids");
    writer.commit();
    EXPECT_EQ(writer.path(), path);
  }
  EXPECT_TRUE(fs::exists(path));
  EXPECT_FALSE(fs::exists(path + ".partial"));

  const H5Reader reader(path);
  EXPECT_TRUE(reader.has("/history/gamma"));
  EXPECT_TRUE(reader.has("/meta/run"));
  EXPECT_FALSE(reader.has("/history/tau"));
  EXPECT_FALSE(reader.has("/history/gamma/deeper"));
  EXPECT_FALSE(reader.has("/nowhere/gamma"));

  const Table table = reader.read_table("/history");
  EXPECT_EQ(table.name(), "history");
  EXPECT_EQ(table.description(), history.description());
  ASSERT_EQ(table.columns().size(), history.columns().size());
  for (std::size_t c = 0; c < history.columns().size(); ++c) {
    const auto& expected = history.columns()[c];
    const auto& actual = table.columns()[c];
    EXPECT_EQ(actual.name, expected.name) << "column order must survive the round trip";
    EXPECT_EQ(actual.unit, expected.unit);
    EXPECT_EQ(actual.description, expected.description);
    expect_bitwise_equal(actual.values, expected.values);
  }
  EXPECT_EQ(reader.read_int_attribute("/history", "rows"), 8);
  EXPECT_EQ(reader.read_string_attribute("/history/gamma", "unit"), "1");

  EXPECT_EQ(reader.read_string_attribute("/", "title"), "shakedown test \u00b5m");
  EXPECT_EQ(bits(reader.read_double_attribute("/", "dt")), bits(1.0 / 3.0));
  EXPECT_EQ(reader.read_int_attribute("/", "seed"), -9'007'199'254'740'993);
  EXPECT_EQ(reader.read_int_attribute("/meta/run", "complete"), 1);
  EXPECT_EQ(reader.read_string_attribute("/meta/run", "status"), "ok");

  EXPECT_EQ(reader.read_text("/meta", "scene"), scene);
  EXPECT_EQ(reader.read_string_attribute("/meta/scene", "description"), "resolved scene (TOML)");

  std::size_t rows = 0;
  std::size_t cols = 0;
  expect_bitwise_equal(reader.read_array("/packing", "position", &rows, &cols), positions);
  EXPECT_EQ(rows, 3u);
  EXPECT_EQ(cols, 2u);
  expect_bitwise_equal(reader.read_array("/packing", "radius", &rows, &cols), radii);
  EXPECT_EQ(rows, 2u);
  EXPECT_EQ(cols, 1u);
  EXPECT_EQ(reader.read_string_attribute("/packing/position", "unit"), "d");
  EXPECT_EQ(reader.read_indices("/packing", "id"), ids);
}

TEST_F(Hdf5IoTest, EmptyTableRoundTrips) {
  const std::string path = file("empty.h5");
  Table empty("cycles", "no cycle completed");
  empty.add_column("cycle", "1", "cycle number");
  empty.add_column("dissipation", "J", "loop dissipation");
  {
    H5Writer writer(path);
    writer.write_table("/cycles", empty);
    writer.commit();
  }
  const Table table = H5Reader(path).read_table("/cycles");
  ASSERT_EQ(table.columns().size(), 2u);
  EXPECT_EQ(table.columns()[1].name, "dissipation");
  EXPECT_EQ(table.rows(), 0u);
}

TEST_F(Hdf5IoTest, ReadTableWithoutColumnsAttributeUsesDatasets) {
  // A file with our layout but written by another tool, which knows nothing of `columns`.
  const std::string path = file("foreign.h5");
  {
    H5::H5File file(path, H5F_ACC_TRUNC);
    H5::Group group = file.createGroup("/history");
    const std::vector<double> tau = {1.0, 2.0};
    const std::vector<double> gamma = {0.5, -0.5};
    const hsize_t size = 2;
    const H5::DataSpace space(1, &size);
    file.createDataSet("/history/tau", H5::PredType::IEEE_F64LE, space)
        .write(tau.data(), H5::PredType::NATIVE_DOUBLE);
    file.createDataSet("/history/gamma", H5::PredType::IEEE_F64LE, space)
        .write(gamma.data(), H5::PredType::NATIVE_DOUBLE);
    group.createGroup("not_a_column");
  }
  const Table table = H5Reader(path).read_table("/history");
  ASSERT_EQ(table.columns().size(), 2u);
  EXPECT_EQ(table.values("tau"), (std::vector<double>{1.0, 2.0}));
  EXPECT_EQ(table.values("gamma"), (std::vector<double>{0.5, -0.5}));
  EXPECT_EQ(table.column("tau").unit, "");
}

// A writer that goes away without commit() (an exception) leaves no file under any name
// (no corrupt .partial) and the earlier file under the final name as it was.
TEST_F(Hdf5IoTest, UncommittedWriterLeavesNothingAndKeepsTheEarlierFile) {
  const std::string path = file("crashed.h5");
  {
    H5Writer earlier(path);
    earlier.write_attributes("/", {{"attempt", std::int64_t{1}}});
    earlier.commit();
  }
  {
    H5Writer writer(path);
    writer.write_table("/history", history_table());
    EXPECT_TRUE(fs::exists(path + ".partial")) << "created at once: a bad folder fails early";
  }
  EXPECT_FALSE(fs::exists(path + ".partial"));
  EXPECT_EQ(H5Reader(path).read_int_attribute("/", "attempt"), 1);
}

TEST_F(Hdf5IoTest, CommitReplacesAnOlderFile) {
  const std::string path = file("run.h5");
  for (const std::int64_t attempt : {1, 2}) {
    H5Writer writer(path);
    writer.write_attributes("/", {{"attempt", attempt}});
    writer.commit();
  }
  EXPECT_EQ(H5Reader(path).read_int_attribute("/", "attempt"), 2);
}

TEST_F(Hdf5IoTest, WriteAfterCommitThrows) {
  H5Writer writer(file("run.h5"));
  writer.commit();
  EXPECT_THROW(writer.write_attributes("/", {{"late", 1.0}}), Error);
  EXPECT_THROW(writer.commit(), Error);
}

TEST_F(Hdf5IoTest, WritingAnObjectTwiceThrowsNamingIt) {
  H5Writer writer(file("twice.h5"));
  writer.write_indices("/packing", "id", {1, 2}, "ids");
  const std::string message =
      error_message([&] { writer.write_indices("/packing", "id", {3}, "ids"); });
  EXPECT_NE(message.find("twice.h5.partial"), std::string::npos) << message;
  EXPECT_NE(message.find("/packing/id"), std::string::npos) << message;
}

TEST_F(Hdf5IoTest, ArrayOfWrongSizeThrows) {
  H5Writer writer(file("array.h5"));
  const std::string message = error_message([&] {
    writer.write_array("/packing", "position", {1.0, 2.0, 3.0}, 2, 2, "d", "");
  });
  EXPECT_NE(message.find("/packing/position"), std::string::npos) << message;
}

TEST_F(Hdf5IoTest, WriterInMissingFolderThrowsNamingFile) {
  const std::string path = file("no/such/folder/run.h5");
  const std::string message = error_message([&] { H5Writer writer(path); });
  EXPECT_NE(message.find(path), std::string::npos) << message;
}

TEST_F(Hdf5IoTest, MissingFileThrowsNamingIt) {
  const std::string path = file("packing.h5");
  const std::string message = error_message([&] { H5Reader reader(path); });
  EXPECT_NE(message.find(path), std::string::npos) << message;
}

TEST_F(Hdf5IoTest, NonHdf5FileThrowsNamingIt) {
  const std::string path = file("packing.h5");
  std::ofstream(path) << "not hdf5\n";
  const std::string message = error_message([&] { H5Reader reader(path); });
  EXPECT_NE(message.find(path), std::string::npos) << message;
}

TEST_F(Hdf5IoTest, MissingObjectsThrowNamingFileAndObject) {
  const std::string path = file("packing.h5");
  {
    H5Writer writer(path);
    writer.write_table("/history", history_table());
    writer.commit();
  }
  const H5Reader reader(path);
  const auto expect_names = [&](const std::string& message, const std::string& object) {
    EXPECT_NE(message.find("packing.h5"), std::string::npos) << message;
    EXPECT_NE(message.find(object), std::string::npos) << message;
  };
  expect_names(error_message([&] { (void)reader.read_array("/history", "tau"); }), "/history/tau");
  expect_names(error_message([&] { (void)reader.read_array("/packing", "position"); }),
               "/packing/position");
  expect_names(error_message([&] { (void)reader.read_table("/cycles"); }), "/cycles");
  expect_names(error_message([&] { (void)reader.read_text("/meta", "scene"); }), "/meta/scene");
  expect_names(error_message([&] { (void)reader.read_int_attribute("/history", "seed"); }), "seed");
  expect_names(error_message([&] { (void)reader.read_string_attribute("/nowhere", "unit"); }),
               "/nowhere");
  // Present, but of the wrong kind.
  expect_names(error_message([&] { (void)reader.read_int_attribute("/history", "description"); }),
               "description");
  expect_names(error_message([&] { (void)reader.read_text("/history", "gamma"); }),
               "/history/gamma");
  expect_names(error_message([&] { (void)reader.read_table("/history/gamma"); }), "/history/gamma");
}

/// A Python interpreter that can import h5py, or "" if there is none. The first python3 on
/// PATH may be a virtualenv without Debian's python3-h5py, so /usr/bin/python3 is tried too.
std::string python_with_h5py() {
  for (const std::string python : {"python3", "/usr/bin/python3"})
    if (std::system((python + " -c 'import h5py' >/dev/null 2>&1").c_str()) == 0) return python;
  return {};
}

TEST_F(Hdf5IoTest, H5pyReadsTheFileWithoutOurCode) {
  const std::string python = python_with_h5py();
  if (python.empty()) GTEST_SKIP() << "no python3 with h5py";

  const std::string path = file("run.h5");
  {
    Table history("history", "cyclic shear history");
    history.add_column("time", "s", "simulation time");
    history.add_column("gamma", "1", "engineering shear strain \u03b3");
    history.append_row({0.0, 0.0});
    history.append_row({0.5, 1.0 / 3.0});
    history.append_row({1.0, -0.0});
    H5Writer writer(path);
    writer.write_table("/history", history);
    writer.write_attributes(
        "/",
        {{"title", std::string("shear test \u00b5m")}, {"dt", 0.25}, {"seed", std::int64_t{42}}});
    writer.write_text("/meta", "scene", "[dem]\nseed = 42\n", "resolved scene");
    writer.commit();
  }

  const std::string script_path = file("check.py");
  std::ofstream(script_path) << R"(import math, sys
import h5py, numpy as np

with h5py.File(sys.argv[1], "r") as f:
    gamma = f["history/gamma"]
    assert gamma.dtype == np.float64 and gamma.shape == (3,), (gamma.dtype, gamma.shape)
    assert list(gamma[...]) == [0.0, 1.0 / 3.0, 0.0], list(gamma[...])
    assert math.copysign(1.0, gamma[2]) == -1.0, "-0.0 lost its sign"
    unit = gamma.attrs["unit"]
    assert isinstance(unit, str) and unit == "1", repr(unit)
    description = gamma.attrs["description"]
    assert isinstance(description, str), repr(description)
    assert description == "engineering shear strain \u03b3", repr(description)
    assert list(f["history"].keys()) == ["gamma", "time"], list(f["history"].keys())
    assert f["history"].attrs["columns"] == "time,gamma"
    assert f["history"].attrs["rows"] == 3 and f["history"].attrs["rows"].dtype == np.int64
    title = f.attrs["title"]
    assert isinstance(title, str) and title == "shear test \u00b5m", repr(title)
    assert f.attrs["dt"] == 0.25 and f.attrs["seed"] == 42
    assert f["meta/scene"].asstr()[()] == "[dem]\nseed = 42\n"
sys.exit(0)
)";
  const std::string command = python + " '" + script_path + "' '" + path + "'";
  EXPECT_EQ(std::system(command.c_str()), 0) << command << " failed (its stderr is above)";
}

TEST_F(Hdf5IoTest, CsvHasUnitHeaderAndExactValues) {
  const std::string path = file("history.csv");
  const Table history = history_table();
  shakedown::io::write_csv(path, history);
  EXPECT_FALSE(fs::exists(path + ".partial"));

  std::ifstream in(path);
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header, "time [s],gamma [1],alpha [rad]");

  std::vector<double> time;
  std::vector<double> gamma;
  std::vector<std::string> gamma_text;
  for (std::string line; std::getline(in, line);) {
    std::istringstream fields(line);
    std::string field;
    std::getline(fields, field, ',');
    time.push_back(std::strtod(field.c_str(), nullptr));
    std::getline(fields, field, ',');
    gamma_text.push_back(field);
    gamma.push_back(std::strtod(field.c_str(), nullptr));
  }
  ASSERT_EQ(gamma.size(), history.rows());
  expect_bitwise_equal(time, history.values("time"));
  const auto& expected = history.values("gamma");
  for (std::size_t i = 0; i < expected.size(); ++i) {
    if (std::isnan(expected[i])) {
      EXPECT_EQ(gamma_text[i], "nan");
      EXPECT_TRUE(std::isnan(gamma[i]));
    } else {
      // 17 significant digits identify every double, so strtod gives back the same bits.
      EXPECT_EQ(bits(gamma[i]), bits(expected[i])) << gamma_text[i];
    }
  }
  EXPECT_EQ(gamma_text[1], "-0");
}

TEST_F(Hdf5IoTest, CsvInMissingFolderThrowsNamingFile) {
  const std::string path = file("no/such/folder/history.csv");
  const std::string message =
      error_message([&] { shakedown::io::write_csv(path, history_table()); });
  EXPECT_NE(message.find(path), std::string::npos) << message;
}

}  // namespace

// A staged folder replaces an earlier report only when committed, as a whole; without
// commit it leaves nothing.
TEST_F(Hdf5IoTest, StagedFolderReplacesTheFolderOnlyOnCommit) {
  const std::string folder = file("report");
  {
    shakedown::io::StagedFolder staged(folder, "fit");
    std::ofstream(staged.staging() + "/old.txt") << "old";
    EXPECT_EQ(staged.commit(), folder);
  }
  {
    shakedown::io::StagedFolder staged(folder, "fit");
    std::ofstream(staged.staging() + "/new.txt") << "new";
  }
  EXPECT_TRUE(fs::exists(folder + "/old.txt"));
  EXPECT_FALSE(fs::exists(folder + "/new.txt"));
  EXPECT_FALSE(fs::exists(folder + ".partial"));
  {
    shakedown::io::StagedFolder staged(folder + "/", "fit");  // a trailing slash is the folder
    EXPECT_EQ(staged.staging(), folder + ".partial");
    std::ofstream(staged.staging() + "/new.txt") << "new";
    staged.commit();
  }
  EXPECT_FALSE(fs::exists(folder + "/old.txt"));
  EXPECT_TRUE(fs::exists(folder + "/new.txt"));
  EXPECT_FALSE(fs::exists(folder + ".partial"));
  const std::string fresh = file("fresh_report");
  shakedown::io::StagedFolder staged(fresh, "fit");
  staged.commit();
  EXPECT_TRUE(fs::is_directory(fresh));
  EXPECT_TRUE(fs::exists(fresh + "/" + shakedown::io::kReportMarker));
}

namespace {

/// Every file under `dir`, by relative path, with its contents.
std::map<std::string, std::string> tree_of(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& entry : fs::recursive_directory_iterator(dir)) {
    if (!entry.is_regular_file()) continue;
    std::ifstream in(entry.path(), std::ios::binary);
    std::stringstream text;
    text << in.rdbuf();
    files[fs::relative(entry.path(), dir).string()] = text.str();
  }
  return files;
}

}  // namespace

// A report folder replaces only an empty folder or a report of its own kind (its marker):
// `fit -o RUNS_DIR` deleted the DEM runs it fitted, `compare -o "$PWD"` the working folder's
// files. Anything else, and a user's folder under one of the staging names, is refused
// before any work and left exactly as it was.
TEST_F(Hdf5IoTest, StagedFolderReplacesOnlyAReportOfItsKind) {
  const std::string users = file("runs");
  fs::create_directories(users + "/sub");
  std::ofstream(users + "/run.h5") << "a DEM run";
  std::ofstream(users + "/sub/notes.txt") << "notes";
  const auto before = tree_of(folder_);
  for (const std::string kind : {"fit", "compare", "demo", "model accuracy"}) {
    const std::string message =
        error_message([&] { shakedown::io::StagedFolder staged(users, kind); });
    EXPECT_NE(message.find("is a folder that is not a shakedown " + kind + " report"),
              std::string::npos)
        << message;
    EXPECT_NE(message.find("left alone"), std::string::npos) << message;
  }
  EXPECT_EQ(tree_of(folder_), before);
  EXPECT_FALSE(fs::exists(users + ".partial"));

  const std::string empty = file("empty");
  fs::create_directories(empty);
  shakedown::io::StagedFolder(empty, "compare").commit();
  EXPECT_TRUE(fs::exists(empty + "/" + shakedown::io::kReportMarker));
  // A compare report is not a fit report.
  EXPECT_NE(error_message([&] {
              shakedown::io::StagedFolder staged(empty, "fit");
            }).find("not a shakedown fit report"),
            std::string::npos);
  // A user's folder under the staging, incomplete or old name is not removed either.
  for (const char* suffix : {".partial", ".incomplete", ".old"}) {
    const std::string mine = empty + suffix;
    fs::create_directories(mine);
    std::ofstream(mine + "/keep.txt") << "mine";
    EXPECT_NE(error_message([&] {
                shakedown::io::StagedFolder staged(empty, "compare");
              }).find("left alone"),
              std::string::npos)
        << suffix;
    EXPECT_TRUE(fs::exists(mine + "/keep.txt")) << suffix;
    fs::remove_all(mine);
  }
  // A file, and a link to a folder, are not report folders.
  const std::string plain = file("plain.txt");
  std::ofstream(plain) << "text";
  EXPECT_NE(error_message([&] {
              shakedown::io::StagedFolder staged(plain, "fit");
            }).find("is an existing file"),
            std::string::npos);
  fs::create_directory_symlink(users, file("link"));
  EXPECT_NE(error_message([&] {
              shakedown::io::StagedFolder staged(file("link"), "fit");
            }).find("symbolic link"),
            std::string::npos);
  EXPECT_EQ(tree_of(users), (std::map<std::string, std::string>{{"run.h5", "a DEM run"},
                                                                {"sub/notes.txt", "notes"}}));
  for (const char* name : {".", ".."})
    EXPECT_NE(error_message([&] {
                shakedown::io::StagedFolder staged(name, "fit");
              }).find("give it a name"),
              std::string::npos);
}

// A report that is not complete (interrupted, or its fit failed) never replaces a complete
// one: it goes to <folder>.incomplete and the complete report stays; over nothing, or over
// an incomplete report, it takes the folder's name.
TEST_F(Hdf5IoTest, IncompleteReportNeverReplacesACompleteOne) {
  const std::string folder = file("fit_report");
  {
    shakedown::io::StagedFolder staged(folder, "fit");
    std::ofstream(staged.staging() + "/report.md") << "first, interrupted";
    EXPECT_EQ(staged.commit(false), folder);
  }
  {
    shakedown::io::StagedFolder staged(folder, "fit");
    std::ofstream(staged.staging() + "/report.md") << "complete";
    EXPECT_EQ(staged.destination(true), folder);
    EXPECT_EQ(staged.commit(true), folder);
  }
  for (const char* again : {"failed", "interrupted again"}) {
    shakedown::io::StagedFolder staged(folder, "fit");
    std::ofstream(staged.staging() + "/report.md") << again;
    EXPECT_EQ(staged.commit(false), folder + ".incomplete");
  }
  EXPECT_EQ(tree_of(folder)["report.md"], "complete");
  EXPECT_EQ(tree_of(folder + ".incomplete")["report.md"], "interrupted again");
}

// Every name a command writes is checked against every input by identity, before any work:
// the main file, its .partial and .lock, a checkpoint, a CSV table, a replaced folder that
// holds an input or the working folder; the program's temporary names are refused as -o.
TEST_F(Hdf5IoTest, OutputPlanRefusesEveryOutputNameThatIsAnInput) {
  const std::string scene = file("q.checkpoint.h5");  // a scene named like a checkpoint
  std::ofstream(scene) << "[grains]\n";
  const auto refused = [&](const std::function<void(shakedown::io::OutputPlan&)>& declare) {
    shakedown::io::OutputPlan plan;
    plan.input(scene);
    declare(plan);
    return error_message([&] { plan.claim(); });
  };
  EXPECT_NE(refused([&](auto& plan) {
              plan.file(file("q.checkpoint.h5"));
            }).find("would destroy the input"),
            std::string::npos);
  EXPECT_NE(refused([&](auto& plan) {
              plan.file(file("./q.checkpoint.h5"));
            }).find("would destroy the input"),
            std::string::npos);
  fs::create_symlink(scene, file("alias.h5"));
  EXPECT_NE(refused([&](auto& plan) { plan.file(file("alias.h5")); }).find("is the input"),
            std::string::npos);
  // The lock file of an output is created and removed too.
  std::ofstream(file("x.h5.lock")) << "scene";
  {
    shakedown::io::OutputPlan plan;
    plan.input(file("x.h5.lock"));
    plan.file(file("x.h5"));
    EXPECT_NE(error_message([&] { plan.claim(); }).find("x.h5.lock is the input"),
              std::string::npos);
  }
  // A replaced folder that holds an input, or the working folder.
  shakedown::io::StagedFolder(file("report"), "compare").commit();
  std::ofstream(file("report/run.h5")) << "run";
  {
    shakedown::io::OutputPlan plan;
    plan.input(file("report/run.h5"));
    plan.report_folder(file("report"), "compare");
    EXPECT_NE(error_message([&] { plan.claim(); }).find("holds the input"), std::string::npos);
  }
  {
    const fs::path here = fs::current_path();
    fs::current_path(file("report"));
    shakedown::io::OutputPlan plan;
    plan.report_folder(file("report"), "compare");
    const std::string message = error_message([&] { plan.claim(); });
    fs::current_path(here);
    EXPECT_NE(message.find("holds the working folder"), std::string::npos) << message;
  }
  for (const char* name : {"run.h5.partial", "run.h5.lock"}) {
    shakedown::io::OutputPlan plan;
    plan.file(file(name));
    EXPECT_NE(error_message([&] { plan.claim(); }).find("temporary files"), std::string::npos)
        << name;
  }
  EXPECT_TRUE(fs::exists(scene));
  EXPECT_TRUE(fs::exists(file("x.h5.lock")));
}

// Every file of a plan is locked, so two commands that share any name (a checkpoint, a CSV
// table) cannot write it at once; the locks go when the plan does.
TEST_F(Hdf5IoTest, OutputPlanLocksEveryFile) {
  shakedown::io::OutputPlan running;
  running.file(file("pw.h5"));
  running.file(file("pw.checkpoint.h5"));
  running.claim();
  shakedown::io::OutputPlan second;
  second.file(file("pw.checkpoint.h5"));
  EXPECT_NE(error_message([&] { second.claim(); }).find("being written by another shakedown"),
            std::string::npos);
}

// One writer per output: a second lock on the same output is refused with a message naming
// the output and the holder, and the lock file goes with the lock (two runs writing one
// -o would share one .partial and lose one result).
TEST_F(Hdf5IoTest, SecondWriterOfAnOutputIsRefused) {
  const std::string output = file("locked.h5");
  {
    const shakedown::io::OutputLock first(output);
    EXPECT_TRUE(fs::exists(output + ".lock"));
    const std::string message = error_message([&] { shakedown::io::OutputLock second(output); });
    EXPECT_NE(message.find("locked.h5 is being written by another shakedown (process " +
                           std::to_string(::getpid()) + ")"),
              std::string::npos)
        << message;
    // A staged folder locks its folder too.
    const shakedown::io::StagedFolder folder(file("locked_report"), "fit");
    EXPECT_NE(error_message([&] {
                shakedown::io::StagedFolder again(file("locked_report"), "fit");
              }).find("another shakedown"),
              std::string::npos);
  }
  EXPECT_FALSE(fs::exists(output + ".lock"));
  const shakedown::io::OutputLock again(output);  // free once released
  // A missing folder is found when the lock is taken, before any work.
  EXPECT_NE(error_message([&] {
              shakedown::io::OutputLock lock(file("no/such/folder.h5"));
            }).find("does the folder exist"),
            std::string::npos);
}

namespace {

std::string file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

}  // namespace

// Every file H5Writer writes carries the digest of its bytes, and H5Reader refuses a file
// whose bytes changed afterwards, wherever the change is: before the digest, a flipped byte
// in a dataset was read as a wrong number and one in HDF5's own structures could crash the
// library. A file without the trailer (another program's, or one cut short) is read as is.
TEST_F(Hdf5IoTest, FileWithChangedBytesIsRefusedAsDamaged) {
  const std::string path = file("digest.h5");
  {
    H5Writer out(path);
    out.write_table("/history", history_table());
    out.write_attributes("/meta", {{"kind", std::string("test")}});
    out.commit();
  }
  const std::string bytes = file_bytes(path);
  ASSERT_GT(bytes.size(), 24u);
  EXPECT_EQ(bytes.substr(bytes.size() - 24, 8), "SHKD-FNV");
  EXPECT_TRUE(H5Reader(path).has_digest());
  const std::size_t image = bytes.size() - 24;
  // Positions spread over the image: the superblock, object headers, the data.
  for (std::size_t k = 0; k < 16; ++k) {
    const std::size_t at = (k * 7919 + 13) % image;
    std::string damaged = bytes;
    damaged[at] = static_cast<char>(damaged[at] ^ (1 << (k % 8)));
    const std::string copy = file("damaged.h5");
    write_bytes(copy, damaged);
    const std::string message = error_message([&] { H5Reader in(copy); });
    EXPECT_NE(message.find("the file is damaged"), std::string::npos)
        << "byte " << at << ": " << message;
  }
  const std::string bare = file("bare.h5");
  write_bytes(bare, bytes.substr(0, image));
  const H5Reader unchecked(bare);
  EXPECT_FALSE(unchecked.has_digest());
  expect_bitwise_equal(unchecked.read_table("/history").values("gamma"),
                       history_table().values("gamma"));
}

// The files of one result appear together: until publish() none is under its final name,
// and a group never published leaves no .partial and the earlier files as they were.
TEST_F(Hdf5IoTest, PendingFilesAppearTogetherOrNotAtAll) {
  const std::string a = file("a.csv"), b = file("b.h5");
  std::ofstream(a) << "earlier";
  {
    shakedown::io::PendingFiles pending;
    shakedown::io::write_csv(a, history_table(), &pending);
    H5Writer out(b);
    out.write_table("/history", history_table());
    out.commit(&pending);
    EXPECT_EQ(file_bytes(a), "earlier");
    EXPECT_FALSE(fs::exists(b));
  }
  EXPECT_EQ(file_bytes(a), "earlier");
  EXPECT_FALSE(fs::exists(a + ".partial"));
  EXPECT_FALSE(fs::exists(b + ".partial"));
  shakedown::io::PendingFiles pending;
  shakedown::io::write_csv(a, history_table(), &pending);
  H5Writer out(b);
  out.write_table("/history", history_table());
  out.commit(&pending);
  pending.publish();
  EXPECT_NE(file_bytes(a), "earlier");
  EXPECT_TRUE(fs::exists(b));
  EXPECT_FALSE(fs::exists(a + ".partial"));
}

// A run file whose /history dataspace is damaged to claim ~10^12 values (a fuzz_run_file
// input) would make read_table allocate 10 TB (std::bad_alloc, or an ASan abort): the
// reader compares the claimed size with what the file stores and refuses it.
TEST(Hdf5Damaged, DatasetClaimingMoreValuesThanTheFileHoldsIsRefused) {
  const std::string file =
      std::string(SHAKEDOWN_SOURCE_DIR) + "/tests/data/fuzz_run_file_huge_dataspace.h5";
  shakedown::io::H5Reader in(file);
  try {
    (void)in.read_table("/history");
    ADD_FAILURE() << "the damaged table was read";
  } catch (const shakedown::Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("claims"), std::string::npos) << what;
    EXPECT_NE(what.find("the file is damaged"), std::string::npos) << what;
    EXPECT_NE(what.find(file), std::string::npos) << what;
  }
}
