// A small RAII layer over the HDF5 1.10 C API: files, groups, datasets, attributes.
//
//   H5File f = H5File::create("out.h5");
//   H5Group g = f.create_group("fields");
//   H5Dataset d = g.write("B_T", values, {ny, nx, 2}, {.deflate_level = 4});
//   d.set_units("T");
//
// Every handle closes its HDF5 object when it goes out of scope; handles are move-only.
// Failures throw Error(Code::kIo, ...) whose message names the file and the object (and the
// innermost HDF5 error description); HDF5's own printing of error stacks is switched off.
// Storage types are fixed: doubles as IEEE f64 little-endian, integers as signed 64-bit
// little-endian, strings as variable-length UTF-8 (fixed-length strings are read too).
//
// Thread safety: the Debian HDF5 build is not thread-safe; use these objects from one thread.
#pragma once

#include <hdf5.h>

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "core/error.h"

namespace magbrush {

// An owned HDF5 identifier (file, group, dataset, attribute, dataspace, type, property list).
class H5Id {
 public:
  using Closer = herr_t (*)(hid_t);
  H5Id() = default;
  H5Id(hid_t id, Closer closer) : id_(id), closer_(closer) {}
  H5Id(H5Id&& other) noexcept;
  H5Id& operator=(H5Id&& other) noexcept;
  H5Id(const H5Id&) = delete;
  H5Id& operator=(const H5Id&) = delete;
  ~H5Id() { reset(); }

  hid_t get() const { return id_; }
  bool valid() const { return id_ >= 0; }
  void reset();
  // Gives up ownership and returns the id.
  hid_t release() {
    const hid_t id = id_;
    id_ = -1;
    return id;
  }

 private:
  hid_t id_ = -1;
  Closer closer_ = nullptr;
};

// Storage options of a dataset. `chunk` empty means contiguous storage, unless compression
// or an extendable first dimension needs chunks: then a chunk shape is chosen (about 64 KiB).
struct DatasetOptions {
  std::vector<hsize_t> chunk;  // chunk shape, same rank as the dataset
  int deflate_level = 0;       // 0 = no compression, 1..9 = gzip level
};

// Anything that carries attributes (groups, files' root groups, datasets).
class H5Object {
 public:
  H5Object(H5Object&&) noexcept = default;
  H5Object& operator=(H5Object&&) noexcept = default;

  hid_t id() const { return id_.get(); }
  const std::string& file_name() const { return file_; }
  const std::string& path() const { return path_; }  // object path inside the file, "/..."

  // Creates or replaces an attribute on this object.
  void set_attribute(const std::string& name, double value);
  void set_attribute(const std::string& name, std::int64_t value);
  void set_attribute(const std::string& name, int value) {
    set_attribute(name, static_cast<std::int64_t>(value));
  }
  void set_attribute(const std::string& name, const std::string& value);
  void set_attribute(const std::string& name, const char* value) {
    set_attribute(name, std::string(value));
  }
  void set_attribute(const std::string& name, std::span<const double> values);          // 1-D
  void set_attribute(const std::string& name, std::span<const std::int64_t> values);    // 1-D
  void set_attribute(const std::string& name, const std::vector<std::string>& values);  // 1-D
  // The `units` attribute (H5MD and this project: SI unit string such as "m s-1").
  void set_units(const std::string& units) { set_attribute("units", units); }

  bool has_attribute(const std::string& name) const;
  double attribute_double(const std::string& name) const;
  std::int64_t attribute_int64(const std::string& name) const;
  std::string attribute_string(const std::string& name) const;
  std::vector<double> attribute_doubles(const std::string& name) const;
  std::vector<std::int64_t> attribute_int64s(const std::string& name) const;
  std::vector<std::string> attribute_strings(const std::string& name) const;  // 1-D

 protected:
  H5Object(H5Id id, std::string file, std::string path)
      : id_(std::move(id)), file_(std::move(file)), path_(std::move(path)) {}
  // Throws Error(kIo) naming `what`, the object `object` (relative names are taken relative to
  // this object's path) and the file.
  [[noreturn]] void fail(const std::string& what, const std::string& object) const;
  std::string child_path(const std::string& name) const;

  H5Id id_;
  std::string file_;
  std::string path_;
};

class H5Dataset : public H5Object {
 public:
  std::vector<hsize_t> shape() const;
  std::vector<double> read_doubles() const;       // converts integer data too
  std::vector<std::int64_t> read_int64s() const;  // REQUIRES: integer data
  std::string read_string() const;                // REQUIRES: scalar string dataset
  // Row `row` along the first dimension (all of the other dimensions), as doubles.
  std::vector<double> read_row_doubles(hsize_t row) const;

  // Extendable datasets (created by H5Group::create_extendable): appends `rows` rows along the
  // first dimension; `data` holds rows x (product of the other dimensions) values.
  void append(std::span<const double> data, hsize_t rows);
  void append(std::span<const std::int64_t> data, hsize_t rows);
  // Extendable datasets: sets the first dimension to `rows` (cutting or growing).
  void resize_rows(hsize_t rows);
  // Extendable datasets: replaces the whole content by `rows` rows.
  void replace(std::span<const double> data, hsize_t rows);
  void replace(std::span<const std::int64_t> data, hsize_t rows);

 private:
  friend class H5Group;
  using H5Object::H5Object;
  void append_raw(const void* data, hid_t mem_type, std::size_t count, hsize_t rows);
};

class H5Group : public H5Object {
 public:
  H5Group create_group(const std::string& name);
  H5Group open_group(const std::string& name) const;
  // Opens the group, creating it (and missing parents) when absent.
  H5Group require_group(const std::string& name);
  // True when a link `name` (a relative path such as "a/b") exists below this group.
  bool contains(const std::string& name) const;
  // Names of the direct members, in HDF5's name order.
  std::vector<std::string> members() const;
  // True when member `name` is a group (false for datasets and missing names).
  bool is_group(const std::string& name) const;
  // Unlinks member `name` (the file does not shrink; HDF5 reuses the space only later).
  void remove(const std::string& name);

  // Writes a new dataset of the given shape (empty shape = scalar); data.size() must equal
  // the product of the shape.
  H5Dataset write(const std::string& name, std::span<const double> data,
                  const std::vector<hsize_t>& shape, const DatasetOptions& options = {});
  H5Dataset write(const std::string& name, std::span<const std::int64_t> data,
                  const std::vector<hsize_t>& shape, const DatasetOptions& options = {});
  H5Dataset write_scalar(const std::string& name, double value);
  H5Dataset write_scalar(const std::string& name, std::int64_t value);
  H5Dataset write_string(const std::string& name, const std::string& value);

  enum class ElementType { kDouble, kInt64 };
  // Creates an empty dataset of shape {0, inner...} whose first dimension grows by
  // H5Dataset::append. Chunks hold `chunk_rows` rows.
  H5Dataset create_extendable(const std::string& name, ElementType type,
                              const std::vector<hsize_t>& inner_shape, hsize_t chunk_rows = 64,
                              int deflate_level = 0);

  H5Dataset open_dataset(const std::string& name) const;
  std::vector<double> read_doubles(const std::string& name) const {
    return open_dataset(name).read_doubles();
  }
  std::vector<std::int64_t> read_int64s(const std::string& name) const {
    return open_dataset(name).read_int64s();
  }
  std::string read_string(const std::string& name) const {
    return open_dataset(name).read_string();
  }

 protected:
  using H5Object::H5Object;

 private:
  H5Dataset write_raw(const std::string& name, const void* data, std::size_t count, hid_t mem_type,
                      hid_t file_type, const std::vector<hsize_t>& shape,
                      const DatasetOptions& options);
};

// A file; as a group it is the root group "/".
class H5File : public H5Group {
 public:
  // Creates (truncating) a file.
  static H5File create(const std::string& path);
  static H5File open_read_only(const std::string& path);
  static H5File open_read_write(const std::string& path);
  // Flushes buffers to disk.
  void flush();
  // Closes the file and every object still open in it. Later use of handles into it fails.
  // When the data cannot be written (a full disk), the file is closed all the same, its
  // unwritten data dropped, and Error(kIo) says why (see is_no_space_left).
  void close();
  // Closes the file dropping whatever is not yet written (for a file about to be removed);
  // never fails.
  void abandon() noexcept;

 private:
  using H5Group::H5Group;
};

// Errors of a write that found the file system full (ENOSPC, or EDQUOT for a quota) are
// Error(kIo) whose message starts with kNoSpaceLeft and names the file.
inline constexpr const char* kNoSpaceLeft = "no space left on device";
bool is_no_space_left(const Error& e);

// A result file that appears at its final path only when complete. Writes go to
// `<path>.tmp-<pid>`; commit() closes the file and renames it to `<path>` (replacing any
// file there). Destroyed without commit(), it closes and removes the temporary file.
class AtomicFile {
 public:
  explicit AtomicFile(std::string final_path);
  // Adopts `partial_path`, the temporary file of an interrupted run (see partial_files): renames
  // it to this process's temporary path and opens it for writing.
  AtomicFile(std::string final_path, const std::string& partial_path);
  ~AtomicFile();
  // Temporary files left for `final_path` by earlier processes (`<path>.tmp-*`), by name.
  static std::vector<std::string> partial_files(const std::string& final_path);
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  H5File& file() { return file_; }
  const std::string& temp_path() const { return temp_path_; }
  const std::string& final_path() const { return final_path_; }
  bool committed() const { return committed_; }
  // REQUIRES: not committed yet. Throws Error(kIo) if the rename fails (the temp file stays).
  void commit() { commit_to(final_path_); }
  // As commit(), renaming to `path` instead of the final path (e.g. a "failed" name).
  void commit_to(const std::string& path);
  // Closes the file dropping unwritten data and removes the temporary file (what the
  // destructor does without commit()). No-op after commit; never fails. Commit after it throws.
  void abandon() noexcept;
  // Closes the file and leaves it at its temporary path, for a later AtomicFile of the same
  // final path to adopt (partial_files): a run stopped on purpose that will be resumed. False
  // (the file removed, as abandon()) when the close fails. No-op after commit or abandon.
  bool keep_partial() noexcept;

 private:
  std::string final_path_;
  std::string temp_path_;
  H5File file_;
  bool committed_ = false;
  bool abandoned_ = false;
};

}  // namespace magbrush
