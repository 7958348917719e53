#include "common/hdf5_io.hpp"

#include <H5Cpp.h>
#include <fcntl.h>
#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

#include "common/digest.hpp"
#include "common/error.hpp"

namespace shakedown::io {

namespace {

/// The digest trailer after an HDF5 image: this magic, then 16 hex digits.
constexpr std::string_view kTrailerMagic = "SHKD-FNV";
constexpr std::size_t kTrailerSize = 8 + 16;

std::string trailer_of(const char* image, std::size_t size) {
  Fnv1a64 digest;
  digest.update(image, size);
  return std::string(kTrailerMagic) + digest_text(digest.value());
}

/// Throws Error if `path` ends in a digest trailer that its content does not match; returns
/// whether it has one.
bool check_digest(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(fmt::format("{}: cannot read the file", path));
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size < static_cast<std::streamoff>(kTrailerSize)) return false;
  std::string trailer(kTrailerSize, '\0');
  in.seekg(size - static_cast<std::streamoff>(kTrailerSize));
  in.read(trailer.data(), static_cast<std::streamsize>(kTrailerSize));
  if (!in || !trailer.starts_with(kTrailerMagic)) return false;  // no digest: read unchecked
  std::uint64_t stored = 0;
  if (!parse_digest(std::string_view(trailer).substr(kTrailerMagic.size()), &stored))
    throw Error(fmt::format("{}: the file is damaged: its digest trailer is not readable", path));
  in.seekg(0);
  Fnv1a64 digest;
  std::vector<char> block(1 << 16);
  auto left = static_cast<std::size_t>(size) - kTrailerSize;
  while (left > 0) {
    const std::size_t n = std::min(left, block.size());
    in.read(block.data(), static_cast<std::streamsize>(n));
    if (!in) throw Error(fmt::format("{}: read error while checking its digest", path));
    digest.update(block.data(), n);
    left -= n;
  }
  if (digest.value() != stored)
    throw Error(fmt::format(
        "{}: the file is damaged: its content digest is {}, the digest written with it {} "
        "(bytes changed after shakedown wrote it)",
        path, digest_text(digest.value()), digest_text(stored)));
  return true;
}

// "/a/b/" or "a/b" → "/a/b"; "" → "/".
std::string normalized(const std::string& group) {
  std::string path = group.empty() || group.front() != '/' ? "/" + group : group;
  while (path.size() > 1 && path.back() == '/') path.pop_back();
  return path;
}

std::string joined(const std::string& group, const std::string& name) {
  const std::string parent = normalized(group);
  return parent == "/" ? "/" + name : parent + "/" + name;
}

std::vector<std::string> split(const std::string& text, char separator) {
  std::vector<std::string> parts;
  std::string part;
  for (char c : text) {
    if (c == separator) {
      parts.push_back(std::move(part));
      part.clear();
    } else {
      part += c;
    }
  }
  parts.push_back(std::move(part));
  return parts;
}

// Components of an absolute path, empty ones (from "//") dropped.
std::vector<std::string> components(const std::string& path) {
  std::vector<std::string> parts;
  for (auto& part : split(path, '/'))
    if (!part.empty()) parts.push_back(std::move(part));
  return parts;
}

std::string basename(const std::string& path) {
  const auto parts = components(path);
  return parts.empty() ? std::string{} : parts.back();
}

// H5Lexists fails (rather than returning false) when an intermediate link is missing or
// is not a group, so the path is checked one component at a time.
bool link_exists(const H5::H5File& file, const std::string& path) {
  const auto parts = components(path);
  std::string prefix;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    prefix += "/" + parts[i];
    if (!file.nameExists(prefix)) return false;
    if (i + 1 < parts.size() && file.childObjType(prefix) != H5O_TYPE_GROUP) return false;
  }
  return true;
}

H5O_type_t object_type(const H5::H5File& file, const std::string& path) {
  return path == "/" ? H5O_TYPE_GROUP : file.childObjType(path);
}

std::string hdf5_reason(const H5::Exception& e) {
  std::string reason = e.getFuncName();
  if (!reason.empty()) reason += ": ";
  return reason + e.getDetailMsg();
}

// Runs `action` and turns an H5::Exception into Error "file: cannot <what> '<object>'".
template <class Action>
auto guarded(const std::string& file, const char* what, const std::string& object, Action&& action)
    -> decltype(action()) {
  try {
    return action();
  } catch (const H5::Exception& e) {
    throw Error(fmt::format("{}: cannot {} '{}' (HDF5: {})", file, what, object, hdf5_reason(e)));
  }
}

H5::StrType variable_string_type() {
  H5::StrType type(H5::PredType::C_S1, H5T_VARIABLE);
  type.setCset(H5T_CSET_UTF8);  // std::string holds UTF-8 (units such as "µm", "γ")
  return type;
}

void write_string_attribute(const H5::H5Object& object, const std::string& name,
                            const std::string& value) {
  if (object.attrExists(name)) object.removeAttr(name);
  const H5::StrType type = variable_string_type();
  H5::Attribute attribute = object.createAttribute(name, type, H5::DataSpace(H5S_SCALAR));
  attribute.write(type, value);
}

void write_attribute(const H5::H5Object& object, const Attribute& attribute) {
  const std::string& name = attribute.name;
  if (const auto* text = std::get_if<std::string>(&attribute.value)) {
    write_string_attribute(object, name, *text);
  } else if (const auto* real = std::get_if<double>(&attribute.value)) {
    if (object.attrExists(name)) object.removeAttr(name);
    object.createAttribute(name, H5::PredType::IEEE_F64LE, H5::DataSpace(H5S_SCALAR))
        .write(H5::PredType::NATIVE_DOUBLE, real);
  } else {
    const auto& integer = std::get<std::int64_t>(attribute.value);
    if (object.attrExists(name)) object.removeAttr(name);
    object.createAttribute(name, H5::PredType::STD_I64LE, H5::DataSpace(H5S_SCALAR))
        .write(H5::PredType::NATIVE_INT64, &integer);
  }
}

void require_object_name(const std::string& file, const std::string& name,
                         const std::string& parent) {
  require(!name.empty() && name.find('/') == std::string::npos && name != "." && name != "..",
          fmt::format("{}: invalid object name '{}' in '{}' (must be non-empty, without '/')", file,
                      name, parent));
}

std::string csv_field(const std::string& text) {
  if (text.find_first_of(",\"\r\n") == std::string::npos) return text;
  std::string quoted = "\"";
  for (char c : text) {
    if (c == '"') quoted += '"';
    quoted += c;
  }
  return quoted + "\"";
}

void rename_partial(const std::string& partial, const std::string& path) {
  std::error_code error;
  std::filesystem::rename(partial, path, error);
  if (error)
    throw Error(fmt::format("{}: cannot rename to '{}': {}", partial, path, error.message()));
}

}  // namespace

// ----------------------------------------------------------------------------------------
// H5Writer

struct H5Writer::Impl {
  H5::H5File file;      // in memory (core driver without backing store)
  std::string partial;  // the file actually being written, named in every error
  int fd = -1;          // the open .partial

  // Closes and removes the .partial (no throw).
  void discard() noexcept {
    if (fd >= 0) ::close(fd);
    fd = -1;
    ::unlink(partial.c_str());
  }
  // A failed write of the image: the .partial goes, the error names file and reason.
  [[noreturn]] void fail(const char* what) {
    const int error = errno;
    discard();
    throw Error(fmt::format("{}: cannot {} the file: {}; nothing was written to {}", partial, what,
                            std::strerror(error), partial.substr(0, partial.size() - 8)));
  }

  // Opens group `group`, creating it and its parents where missing.
  H5::Group ensure_group(const std::string& group) {
    const std::string path = normalized(group);
    std::string prefix;
    for (const auto& part : components(path)) {
      prefix += "/" + part;
      if (!file.nameExists(prefix))
        file.createGroup(prefix).close();
      else if (file.childObjType(prefix) != H5O_TYPE_GROUP)
        throw Error(fmt::format("{}: '{}' exists and is not a group", partial, prefix));
    }
    return file.openGroup(path);
  }

  void require_new(const std::string& object) const {
    require(!link_exists(file, object),
            fmt::format("{}: '{}' already exists; each object is written once", partial, object));
  }

  H5::DataSet create_doubles(const std::string& object, const double* values,
                             const std::vector<hsize_t>& dims) {
    const H5::DataSpace space(static_cast<int>(dims.size()), dims.data());
    H5::DataSet dataset = file.createDataSet(object, H5::PredType::IEEE_F64LE, space);
    if (space.getSimpleExtentNpoints() > 0) dataset.write(values, H5::PredType::NATIVE_DOUBLE);
    return dataset;
  }
};

H5Writer::H5Writer(std::string path) : impl_(nullptr), path_(std::move(path)) {
  H5::Exception::dontPrint();
  auto impl = std::make_unique<Impl>();
  impl->partial = path_ + ".partial";
  // The .partial is created now, so a missing or read-only folder is found before the
  // writes; the HDF5 file itself is built in memory and written out by commit().
  impl->fd = ::open(impl->partial.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (impl->fd < 0)
    throw Error(
        fmt::format("{}: cannot create the file: {}; does the folder exist and is it "
                    "writable?",
                    impl->partial, std::strerror(errno)));
  try {
    H5::FileAccPropList access;
    access.setFcloseDegree(H5F_CLOSE_STRONG);
    // In memory (no backing store): HDF5 never writes to disk, so a full disk or a file
    // size limit cannot fail inside HDF5, whose error paths (a failed H5Fclose closed
    // again) crash. commit() writes the image with checked write(2) calls.
    access.setCore(1 << 20, false);
    impl->file = H5::H5File(impl->partial, H5F_ACC_TRUNC, H5::FileCreatPropList::DEFAULT, access);
  } catch (const H5::Exception& e) {
    ::close(impl->fd);
    ::unlink(impl->partial.c_str());
    throw Error(
        fmt::format("{}: cannot create HDF5 file (HDF5: {})", impl->partial, hdf5_reason(e)));
  }
  impl_ = impl.release();
}

H5Writer::~H5Writer() {
  if (impl_ == nullptr) return;
  if (!committed_) {
    try {
      impl_->file.close();  // in memory: nothing on disk depends on it
    } catch (...) {
      // A destructor must not throw.
    }
    impl_->discard();  // an unfinished file is not left behind under any name
  }
  delete impl_;
}

void H5Writer::write_table(const std::string& group, const Table& table) {
  const std::string path = normalized(group);
  require(!committed_, fmt::format("{}: already committed; cannot write '{}'", path_, path));
  std::string column_list;
  for (const auto& column : table.columns()) {
    require_object_name(impl_->partial, column.name, path);
    require(column.name.find(',') == std::string::npos,
            fmt::format("{}: column name '{}' in '{}' contains ','", impl_->partial, column.name,
                        path));
    require(
        column.values.size() == table.rows(),
        fmt::format("{}: column '{}' of table '{}' has {} values, the table {} rows",
                    impl_->partial, column.name, table.name(), column.values.size(), table.rows()));
    if (!column_list.empty()) column_list += ',';
    column_list += column.name;
  }
  guarded(impl_->partial, "write table", path, [&] {
    const H5::Group h5group = impl_->ensure_group(path);
    for (const auto& column : table.columns()) {
      const std::string object = joined(path, column.name);
      impl_->require_new(object);
      const H5::DataSet dataset =
          impl_->create_doubles(object, column.values.data(), {column.values.size()});
      write_string_attribute(dataset, "unit", column.unit);
      write_string_attribute(dataset, "description", column.description);
    }
    write_string_attribute(h5group, "description", table.description());
    write_attribute(h5group, {"rows", static_cast<std::int64_t>(table.rows())});
    write_string_attribute(h5group, "columns", column_list);
  });
}

void H5Writer::write_attributes(const std::string& group,
                                const std::vector<Attribute>& attributes) {
  const std::string path = normalized(group);
  require(!committed_, fmt::format("{}: already committed; cannot write '{}'", path_, path));
  guarded(impl_->partial, "write attributes on", path, [&] {
    if (link_exists(impl_->file, path) && object_type(impl_->file, path) == H5O_TYPE_DATASET) {
      const H5::DataSet dataset = impl_->file.openDataSet(path);
      for (const auto& attribute : attributes) write_attribute(dataset, attribute);
    } else {
      const H5::Group h5group = impl_->ensure_group(path);
      for (const auto& attribute : attributes) write_attribute(h5group, attribute);
    }
  });
}

void H5Writer::write_text(const std::string& group, const std::string& name,
                          const std::string& text, const std::string& description) {
  const std::string object = joined(group, name);
  require(!committed_, fmt::format("{}: already committed; cannot write '{}'", path_, object));
  require_object_name(impl_->partial, name, normalized(group));
  guarded(impl_->partial, "write text", object, [&] {
    impl_->ensure_group(group);
    impl_->require_new(object);
    const H5::StrType type = variable_string_type();
    H5::DataSet dataset = impl_->file.createDataSet(object, type, H5::DataSpace(H5S_SCALAR));
    dataset.write(text, type);
    write_string_attribute(dataset, "description", description);
  });
}

void H5Writer::write_array(const std::string& group, const std::string& name,
                           const std::vector<double>& row_major, std::size_t rows, std::size_t cols,
                           const std::string& unit, const std::string& description) {
  const std::string object = joined(group, name);
  require(!committed_, fmt::format("{}: already committed; cannot write '{}'", path_, object));
  require_object_name(impl_->partial, name, normalized(group));
  require(row_major.size() == rows * cols,
          fmt::format("{}: array '{}' has {} values for shape ({}, {})", impl_->partial, object,
                      row_major.size(), rows, cols));
  guarded(impl_->partial, "write array", object, [&] {
    impl_->ensure_group(group);
    impl_->require_new(object);
    const std::vector<hsize_t> dims =
        cols == 1 ? std::vector<hsize_t>{rows} : std::vector<hsize_t>{rows, cols};
    const H5::DataSet dataset = impl_->create_doubles(object, row_major.data(), dims);
    write_string_attribute(dataset, "unit", unit);
    write_string_attribute(dataset, "description", description);
  });
}

void H5Writer::write_indices(const std::string& group, const std::string& name,
                             const std::vector<std::int64_t>& values,
                             const std::string& description) {
  const std::string object = joined(group, name);
  require(!committed_, fmt::format("{}: already committed; cannot write '{}'", path_, object));
  require_object_name(impl_->partial, name, normalized(group));
  guarded(impl_->partial, "write indices", object, [&] {
    impl_->ensure_group(group);
    impl_->require_new(object);
    const hsize_t size = values.size();
    const H5::DataSpace space(1, &size);
    H5::DataSet dataset = impl_->file.createDataSet(object, H5::PredType::STD_I64LE, space);
    if (size > 0) dataset.write(values.data(), H5::PredType::NATIVE_INT64);
    write_string_attribute(dataset, "description", description);
  });
}

void H5Writer::commit(PendingFiles* pending) {
  require(!committed_, fmt::format("{}: already committed", path_));
  std::vector<char> image;
  guarded(impl_->partial, "flush file", "/", [&] {
    impl_->file.flush(H5F_SCOPE_GLOBAL);
    const ssize_t size = H5Fget_file_image(impl_->file.getId(), nullptr, 0);
    if (size < 0) throw H5::FileIException("H5Fget_file_image", "cannot size the file image");
    image.resize(static_cast<std::size_t>(size));
    if (H5Fget_file_image(impl_->file.getId(), image.data(), image.size()) != size)
      throw H5::FileIException("H5Fget_file_image", "cannot copy the file image");
    impl_->file.close();
  });
  committed_ = true;  // the HDF5 file is closed; what remains is plain file I/O
  const std::string trailer = trailer_of(image.data(), image.size());
  image.insert(image.end(), trailer.begin(), trailer.end());
  const char* data = image.data();
  std::size_t left = image.size();
  while (left > 0) {
    const ssize_t written = ::write(impl_->fd, data, left);
    if (written < 0 && errno == EINTR) continue;
    if (written <= 0) impl_->fail("write");
    data += written;
    left -= static_cast<std::size_t>(written);
  }
  if (::fdatasync(impl_->fd) != 0 && errno != EINVAL) impl_->fail("flush");
  const int fd = impl_->fd;
  impl_->fd = -1;
  if (::close(fd) != 0) {
    const int error = errno;
    ::unlink(impl_->partial.c_str());
    throw Error(fmt::format("{}: cannot close the file: {}; nothing was written to {}",
                            impl_->partial, std::strerror(error), path_));
  }
  if (pending != nullptr) {
    pending->add(path_);
    return;
  }
  try {
    rename_partial(impl_->partial, path_);
  } catch (...) {
    ::unlink(impl_->partial.c_str());
    throw;
  }
}

// ----------------------------------------------------------------------------------------
// H5Reader

struct H5Reader::Impl {
  H5::H5File file;
  std::string path;

  H5::DataSet open_dataset(const std::string& object) const {
    if (!link_exists(file, object) || object_type(file, object) != H5O_TYPE_DATASET)
      throw Error(fmt::format("{}: no dataset '{}'", path, object));
    return file.openDataSet(object);
  }

  H5::Group open_group(const std::string& object) const {
    if (!link_exists(file, object) || object_type(file, object) != H5O_TYPE_GROUP)
      throw Error(fmt::format("{}: no group '{}'", path, object));
    return file.openGroup(object);
  }

  // Calls `use(h5object)` with the group or dataset `object` (to read its attributes).
  template <class Use>
  auto with_object(const std::string& object, Use&& use) const {
    if (link_exists(file, object)) {
      const H5O_type_t type = object_type(file, object);
      if (type == H5O_TYPE_GROUP) return use(file.openGroup(object));
      if (type == H5O_TYPE_DATASET) return use(file.openDataSet(object));
    }
    throw Error(fmt::format("{}: no group or dataset '{}'", path, object));
  }

  // The scalar attribute `name` of `object`, checked to be of class `type_class`.
  H5::Attribute open_attribute(const H5::H5Object& h5object, const std::string& object,
                               const std::string& name, H5T_class_t type_class,
                               const char* kind) const {
    if (!h5object.attrExists(name))
      throw Error(fmt::format("{}: no attribute '{}' on '{}'", path, name, object));
    H5::Attribute attribute = h5object.openAttribute(name);
    const H5T_class_t actual = attribute.getTypeClass();
    const bool convertible =
        actual == type_class || (type_class == H5T_FLOAT && actual == H5T_INTEGER);
    if (!convertible || attribute.getSpace().getSimpleExtentNpoints() != 1)
      throw Error(
          fmt::format("{}: attribute '{}' on '{}' is not a single {}", path, name, object, kind));
    return attribute;
  }

  std::string string_attribute(const H5::H5Object& h5object, const std::string& object,
                               const std::string& name) const {
    const H5::Attribute attribute = open_attribute(h5object, object, name, H5T_STRING, "string");
    std::string value;
    attribute.read(attribute.getStrType(), value);
    return value;
  }

  std::string optional_string_attribute(const H5::H5Object& h5object, const std::string& object,
                                        const std::string& name) const {
    return h5object.attrExists(name) ? string_attribute(h5object, object, name) : std::string{};
  }

  // Dimensions of `dataset`, checked to have rank in [1, max_rank] and class `type_class`.
  std::vector<hsize_t> checked_shape(const H5::DataSet& dataset, const std::string& object,
                                     int max_rank, H5T_class_t type_class, const char* kind) const {
    const H5::DataSpace space = dataset.getSpace();
    const int rank = space.isSimple() ? space.getSimpleExtentNdims() : 0;
    const H5T_class_t actual = dataset.getTypeClass();
    const bool convertible =
        actual == type_class || (type_class == H5T_FLOAT && actual == H5T_INTEGER);
    if (rank < 1 || rank > max_rank || !convertible)
      throw Error(fmt::format("{}: dataset '{}' is not a {} (found rank {}, {} values)", path,
                              object, kind, rank, class_name(actual)));
    std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
    space.getSimpleExtentDims(dims.data());
    // A damaged dataspace can claim 10^13 values (tests/data/fuzz_run_file_huge_dataspace.h5):
    // refuse what the file cannot hold before allocating for it. A contiguous or compact
    // dataset stores every value; a chunked one may be compressed, but not beyond a factor 1024.
    const auto values = static_cast<double>(space.getSimpleExtentNpoints());
    const double bytes = values * static_cast<double>(dataset.getDataType().getSize());
    const double stored = static_cast<double>(dataset.getStorageSize());
    const bool chunked = dataset.getCreatePlist().getLayout() == H5D_CHUNKED;
    if (bytes > (chunked ? 1024.0 : 1.0) * stored && values > 0)
      throw Error(
          fmt::format("{}: dataset '{}' claims {:g} values but the file stores {:g} "
                      "bytes of it: the file is damaged",
                      path, object, values, stored));
    return dims;
  }

  static const char* class_name(H5T_class_t type_class) {
    switch (type_class) {
      case H5T_INTEGER:
        return "integer";
      case H5T_FLOAT:
        return "float";
      case H5T_STRING:
        return "string";
      default:
        return "non-numeric";
    }
  }
};

H5Reader::H5Reader(std::string path) : impl_(nullptr), path_(std::move(path)) {
  H5::Exception::dontPrint();
  std::error_code error;
  if (!std::filesystem::is_regular_file(path_, error))
    throw Error(fmt::format("{}: no such file", path_));
  has_digest_ = check_digest(path_);
  auto impl = std::make_unique<Impl>();
  impl->path = path_;
  try {
    impl->file = H5::H5File(path_, H5F_ACC_RDONLY);
  } catch (const H5::Exception& e) {
    throw Error(fmt::format("{}: cannot open as an HDF5 file (HDF5: {})", path_, hdf5_reason(e)));
  }
  impl_ = impl.release();
}

H5Reader::~H5Reader() {
  delete impl_;
}

bool H5Reader::has(const std::string& object_path) const {
  const std::string object = normalized(object_path);
  return guarded(path_, "look up", object, [&] { return link_exists(impl_->file, object); });
}

bool H5Reader::has_attribute(const std::string& object, const std::string& name) const {
  const std::string path = normalized(object);
  return guarded(path_, "look up attribute of", path, [&] {
    return impl_->with_object(
        path, [&](const H5::H5Object& h5object) { return h5object.attrExists(name); });
  });
}

Table H5Reader::read_table(const std::string& group) const {
  const std::string path = normalized(group);
  return guarded(path_, "read table", path, [&] {
    const H5::Group h5group = impl_->open_group(path);
    std::vector<std::string> names;
    if (h5group.attrExists("columns")) {
      const std::string list = impl_->string_attribute(h5group, path, "columns");
      if (!list.empty()) names = split(list, ',');
    } else {
      for (hsize_t i = 0; i < h5group.getNumObjs(); ++i)
        if (h5group.childObjType(i) == H5O_TYPE_DATASET)
          names.push_back(h5group.getObjnameByIdx(i));
    }

    Table table(basename(path), impl_->optional_string_attribute(h5group, path, "description"));
    std::vector<H5::DataSet> datasets;
    for (const auto& name : names) {
      const std::string object = joined(path, name);
      datasets.push_back(impl_->open_dataset(object));
      table.add_column(name, impl_->optional_string_attribute(datasets.back(), object, "unit"),
                       impl_->optional_string_attribute(datasets.back(), object, "description"));
    }
    for (std::size_t c = 0; c < datasets.size(); ++c) {
      const std::string object = joined(path, names[c]);
      const auto dims =
          impl_->checked_shape(datasets[c], object, 1, H5T_FLOAT, "1-D numeric dataset");
      auto& values = table.columns()[c].values;
      values.resize(dims[0]);
      if (!values.empty()) datasets[c].read(values.data(), H5::PredType::NATIVE_DOUBLE);
      if (values.size() != table.columns().front().values.size())
        throw Error(fmt::format("{}: column '{}' has {} rows, column '{}' has {}", path_, object,
                                values.size(), joined(path, names.front()),
                                table.columns().front().values.size()));
    }
    if (h5group.attrExists("rows")) {
      std::int64_t rows = 0;
      impl_->open_attribute(h5group, path, "rows", H5T_INTEGER, "integer")
          .read(H5::PredType::NATIVE_INT64, &rows);
      if (!names.empty() && rows != static_cast<std::int64_t>(table.rows()))
        throw Error(fmt::format("{}: group '{}' says rows = {} but its columns have {}", path_,
                                path, rows, table.rows()));
    }
    return table;
  });
}

std::string H5Reader::read_text(const std::string& group, const std::string& name) const {
  const std::string object = joined(group, name);
  return guarded(path_, "read text", object, [&] {
    const H5::DataSet dataset = impl_->open_dataset(object);
    if (dataset.getTypeClass() != H5T_STRING || dataset.getSpace().getSimpleExtentNpoints() != 1)
      throw Error(fmt::format("{}: dataset '{}' is not a single string", path_, object));
    std::string text;
    dataset.read(text, dataset.getStrType());
    return text;
  });
}

std::vector<double> H5Reader::read_array(const std::string& group, const std::string& name,
                                         std::size_t* rows, std::size_t* cols) const {
  const std::string object = joined(group, name);
  return guarded(path_, "read array", object, [&] {
    const H5::DataSet dataset = impl_->open_dataset(object);
    const auto dims =
        impl_->checked_shape(dataset, object, 2, H5T_FLOAT, "1-D or 2-D numeric dataset");
    const std::size_t n_rows = dims[0];
    const std::size_t n_cols = dims.size() == 2 ? dims[1] : 1;
    std::vector<double> values(n_rows * n_cols);
    if (!values.empty()) dataset.read(values.data(), H5::PredType::NATIVE_DOUBLE);
    if (rows != nullptr) *rows = n_rows;
    if (cols != nullptr) *cols = n_cols;
    return values;
  });
}

std::vector<std::int64_t> H5Reader::read_indices(const std::string& group,
                                                 const std::string& name) const {
  const std::string object = joined(group, name);
  return guarded(path_, "read indices", object, [&] {
    const H5::DataSet dataset = impl_->open_dataset(object);
    const auto dims = impl_->checked_shape(dataset, object, 1, H5T_INTEGER, "1-D integer dataset");
    std::vector<std::int64_t> values(dims[0]);
    if (!values.empty()) dataset.read(values.data(), H5::PredType::NATIVE_INT64);
    return values;
  });
}

std::string H5Reader::read_string_attribute(const std::string& object,
                                            const std::string& name) const {
  const std::string path = normalized(object);
  return guarded(path_, "read attribute of", path, [&] {
    return impl_->with_object(path, [&](const H5::H5Object& h5object) {
      return impl_->string_attribute(h5object, path, name);
    });
  });
}

double H5Reader::read_double_attribute(const std::string& object, const std::string& name) const {
  const std::string path = normalized(object);
  return guarded(path_, "read attribute of", path, [&] {
    return impl_->with_object(path, [&](const H5::H5Object& h5object) {
      double value = 0.0;
      impl_->open_attribute(h5object, path, name, H5T_FLOAT, "number")
          .read(H5::PredType::NATIVE_DOUBLE, &value);
      return value;
    });
  });
}

std::int64_t H5Reader::read_int_attribute(const std::string& object,
                                          const std::string& name) const {
  const std::string path = normalized(object);
  return guarded(path_, "read attribute of", path, [&] {
    return impl_->with_object(path, [&](const H5::H5Object& h5object) {
      std::int64_t value = 0;
      impl_->open_attribute(h5object, path, name, H5T_INTEGER, "integer")
          .read(H5::PredType::NATIVE_INT64, &value);
      return value;
    });
  });
}

// ----------------------------------------------------------------------------------------
// CSV

void write_csv(const std::string& path, const Table& table, PendingFiles* pending) {
  const std::string partial = path + ".partial";
  for (const auto& column : table.columns())
    require(column.values.size() == table.rows(),
            fmt::format("{}: column '{}' of table '{}' has {} values, the table {} rows", partial,
                        column.name, table.name(), column.values.size(), table.rows()));
  {
    std::ofstream out(partial, std::ios::binary | std::ios::trunc);
    if (!out)
      throw Error(
          fmt::format("{}: cannot create CSV file; does the folder exist and is it "
                      "writable?",
                      partial));
    const auto& columns = table.columns();
    std::string line;
    for (std::size_t c = 0; c < columns.size(); ++c) {
      if (c > 0) line += ',';
      line += csv_field(columns[c].name + " [" + columns[c].unit + "]");
    }
    out << line << '\n';
    for (std::size_t r = 0; r < table.rows(); ++r) {
      line.clear();
      for (std::size_t c = 0; c < columns.size(); ++c) {
        if (c > 0) line += ',';
        const double value = columns[c].values[r];
        // fmt (unlike printf) ignores the locale; NaN's sign is dropped so readers see "nan".
        line += std::isnan(value) ? std::string("nan") : fmt::format("{:.17g}", value);
      }
      out << line << '\n';
    }
    out.close();
    if (!out) {
      const int error = errno;
      std::error_code ignored;
      std::filesystem::remove(partial, ignored);
      throw Error(fmt::format("{}: writing the CSV file failed ({}); nothing was written to {}",
                              partial, error != 0 ? std::strerror(error) : "write error", path));
    }
  }
  if (pending != nullptr)
    pending->add(path);
  else
    rename_partial(partial, path);
}

void write_text_file(const std::string& path, const std::string& text, PendingFiles* pending) {
  const std::string partial = path + ".partial";
  {
    std::ofstream out(partial, std::ios::binary | std::ios::trunc);
    if (!out)
      throw Error(
          fmt::format("{}: cannot create the file; does the folder exist and is it "
                      "writable?",
                      partial));
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    out.close();
    if (!out) {
      const int error = errno;
      std::error_code ignored;
      std::filesystem::remove(partial, ignored);
      throw Error(fmt::format("{}: writing the file failed ({}); nothing was written to {}",
                              partial, error != 0 ? std::strerror(error) : "write error", path));
    }
  }
  if (pending != nullptr)
    pending->add(path);
  else
    rename_partial(partial, path);
}

// ----------------------------------------------------------------------------------------
// PendingFiles

PendingFiles::~PendingFiles() {
  for (std::size_t k = published_; k < paths_.size(); ++k)
    ::unlink((paths_[k] + ".partial").c_str());
}

void PendingFiles::add(const std::string& path) {
  paths_.push_back(path);
}

void PendingFiles::publish() {
  for (; published_ < paths_.size(); ++published_)
    rename_partial(paths_[published_] + ".partial", paths_[published_]);
}

bool holds_finished_result(const std::string& path) {
  std::error_code error;
  if (!std::filesystem::is_regular_file(path, error)) return false;
  try {
    const H5Reader in(path);
    const auto flag = [&](const char* name) {
      return in.has_attribute("/meta", name) && in.read_int_attribute("/meta", name) != 0;
    };
    return in.has("/meta") && (flag("complete") || flag("collapsed"));
  } catch (const Error&) {
    return false;
  }
}

}  // namespace shakedown::io
