#include "io/hdf5_file.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <filesystem>
#include <map>
#include <numeric>
#include <optional>
#include <string_view>

#include "core/error.h"

namespace magbrush {

namespace {

// Switches off HDF5's automatic error printing once; errors are reported through Error.
void quiet_hdf5() {
  static const bool done = [] {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    return true;
  }();
  (void)done;
}

struct StackSummary {
  std::string innermost;  // the innermost description
  bool no_space = false;  // some level reports ENOSPC or EDQUOT (a full file system or quota)
};

herr_t summarise_level(unsigned n, const H5E_error2_t* err, void* out) {
  auto* s = static_cast<StackSummary*>(out);
  if (err->desc == nullptr) return 0;
  if (n == 0) s->innermost = err->desc;
  // The sec2 driver reports a failed write(2) as "... errno = 28, error message = ...".
  const std::string desc = err->desc;
  if (desc.find("errno = " + std::to_string(ENOSPC) + ",") != std::string::npos ||
      desc.find("errno = " + std::to_string(EDQUOT) + ",") != std::string::npos) {
    s->no_space = true;
  }
  return 0;
}

// The HDF5 error stack in short (then clears the stack).
StackSummary hdf5_stack() {
  StackSummary s;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, summarise_level, &s);
  H5Eclear2(H5E_DEFAULT);
  return s;
}

[[noreturn]] void fail_io(const std::string& what, const std::string& object,
                          const std::string& file) {
  const int saved_errno = errno;
  const StackSummary stack = hdf5_stack();
  std::string msg;
  if (stack.no_space || saved_errno == ENOSPC || saved_errno == EDQUOT) {
    // The driver's own text (time, descriptor, buffer address) says nothing more to a user.
    msg = std::string(kNoSpaceLeft) + " (the file system holding '" + file + "' is full): " + what;
    if (!object.empty()) msg += " '" + object + "'";
  } else {
    msg = what;
    if (!object.empty()) msg += " '" + object + "'";
    msg += " in file '" + file + "'";
    if (!stack.innermost.empty()) msg += " (HDF5: " + stack.innermost + ")";
  }
  throw Error(Code::kIo, msg, Where{.model = "hdf5"});
}

// Points the descriptor of `file` (sec2 driver) at an anonymous memory file, so that the writes
// HDF5 still makes while closing a file that hit an I/O error (a full disk) succeed and are
// dropped. Without this, HDF5 1.10 fails H5Fclose, keeps the half-destroyed file id and
// crashes closing it again at exit. The real file loses its last descriptor: once unlinked,
// its space is free again. False when the descriptor could not be swapped.
bool discard_further_writes(hid_t file) {
  H5Id fapl(H5Fget_access_plist(file), H5Pclose);
  if (!fapl.valid() || H5Pget_driver(fapl.get()) != H5FD_SEC2) return false;
  void* handle = nullptr;
  if (H5Fget_vfd_handle(file, H5P_DEFAULT, &handle) < 0 || handle == nullptr) return false;
  const int fd = *static_cast<int*>(handle);
  const int scratch = ::memfd_create("magbrush-discarded-writes", MFD_CLOEXEC);
  if (scratch < 0) return false;
  const bool ok = ::dup3(scratch, fd, O_CLOEXEC) == fd;
  ::close(scratch);
  if (!ok) return false;
  // A failed flush leaves HDF5's metadata cache half-way (the dirty list still on, which makes
  // every later flush, the one in H5Fclose included, fail at once). A flush that can write
  // again puts it back in order; that it reports the earlier state as an error does not matter.
  H5Fflush(file, H5F_SCOPE_GLOBAL);
  H5Eclear2(H5E_DEFAULT);
  return true;
}

hsize_t product(const std::vector<hsize_t>& shape) {
  return std::accumulate(shape.begin(), shape.end(), hsize_t{1}, std::multiplies<>());
}

// A chunk shape of about 64 KiB for `shape` (first dimension may be 0 or unlimited).
std::vector<hsize_t> default_chunk(const std::vector<hsize_t>& shape, std::size_t elem_bytes) {
  std::vector<hsize_t> chunk(shape);
  for (auto& c : chunk) c = std::max<hsize_t>(c, 1);
  const hsize_t target = std::max<hsize_t>(1, 65536 / elem_bytes);
  // Shrink leading dimensions first: rows are the natural unit of appending.
  for (std::size_t k = 0; k < chunk.size() && product(chunk) > target; ++k) {
    const hsize_t rest = product(chunk) / chunk[k];
    chunk[k] = std::max<hsize_t>(1, target / std::max<hsize_t>(rest, 1));
  }
  return chunk;
}

H5Id string_type() {
  hid_t t = H5Tcopy(H5T_C_S1);
  H5Tset_size(t, H5T_VARIABLE);
  H5Tset_cset(t, H5T_CSET_UTF8);
  return H5Id(t, H5Tclose);
}

// Reads a string from a dataset or attribute of string type `type` (fixed or variable length).
template <typename ReadFn>
bool read_string_with(hid_t type, ReadFn read, std::string& out) {
  if (H5Tget_class(type) != H5T_STRING) return false;
  if (H5Tis_variable_str(type) > 0) {
    H5Id mem = string_type();
    char* p = nullptr;
    if (read(mem.get(), &p) < 0) return false;
    out = p != nullptr ? p : "";
    H5free_memory(p);
    return true;
  }
  const std::size_t n = H5Tget_size(type);
  std::vector<char> buf(n + 1, '\0');
  H5Id mem(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(mem.get(), n + 1);
  H5Tset_strpad(mem.get(), H5T_STR_NULLTERM);
  if (read(mem.get(), buf.data()) < 0) return false;
  out.assign(buf.data());
  return true;
}

}  // namespace

// ---- H5Id ----------------------------------------------------------------------------------

H5Id::H5Id(H5Id&& other) noexcept : id_(other.id_), closer_(other.closer_) { other.id_ = -1; }

H5Id& H5Id::operator=(H5Id&& other) noexcept {
  if (this != &other) {
    reset();
    id_ = other.id_;
    closer_ = other.closer_;
    other.id_ = -1;
  }
  return *this;
}

namespace {
// Files (by name) with data that a dataset's close could not write out of HDF5's chunk cache:
// true when the cause was a full disk. A destructor cannot throw, so H5File::flush() and
// close() report it; without this, a later close could succeed with the data missing.
std::map<std::string, bool>& unwritten_data() {
  static std::map<std::string, bool> files;
  return files;
}
}  // namespace

void H5Id::reset() {
  if (id_ >= 0 && closer_ != nullptr) {
    // An object already closed with its file (H5F_CLOSE_STRONG) fails silently here.
    if (H5Iis_valid(id_) > 0) {
      char file[4096];
      const ssize_t n = closer_ == H5Dclose ? H5Fget_name(id_, file, sizeof file) : -1;
      if (closer_(id_) < 0 && n > 0 && static_cast<std::size_t>(n) < sizeof file) {
        unwritten_data()[std::string(file, static_cast<std::size_t>(n))] |= hdf5_stack().no_space;
      }
    }
    H5Eclear2(H5E_DEFAULT);
  }
  id_ = -1;
}

// ---- H5Object ------------------------------------------------------------------------------

void H5Object::fail(const std::string& what, const std::string& object) const {
  fail_io(what, object.empty() ? path_ : child_path(object), file_);
}

std::string H5Object::child_path(const std::string& name) const {
  if (!name.empty() && name.front() == '/') return name;
  return path_ == "/" ? "/" + name : path_ + "/" + name;
}

namespace {
// Creates (replacing) attribute `name` on `obj` with the given type and space, writes it.
bool write_attribute(hid_t obj, const std::string& name, hid_t file_type, hid_t space,
                     hid_t mem_type, const void* data) {
  if (H5Aexists(obj, name.c_str()) > 0 && H5Adelete(obj, name.c_str()) < 0) return false;
  H5Id attr(H5Acreate2(obj, name.c_str(), file_type, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  if (!attr.valid()) return false;
  return H5Awrite(attr.get(), mem_type, data) >= 0;
}
}  // namespace

void H5Object::set_attribute(const std::string& name, double value) {
  H5Id space(H5Screate(H5S_SCALAR), H5Sclose);
  if (!write_attribute(id(), name, H5T_IEEE_F64LE, space.get(), H5T_NATIVE_DOUBLE, &value)) {
    fail("cannot write attribute '" + name + "' of", "");
  }
}

void H5Object::set_attribute(const std::string& name, std::int64_t value) {
  H5Id space(H5Screate(H5S_SCALAR), H5Sclose);
  if (!write_attribute(id(), name, H5T_STD_I64LE, space.get(), H5T_NATIVE_INT64, &value)) {
    fail("cannot write attribute '" + name + "' of", "");
  }
}

void H5Object::set_attribute(const std::string& name, const std::string& value) {
  H5Id space(H5Screate(H5S_SCALAR), H5Sclose);
  H5Id type = string_type();
  const char* p = value.c_str();
  if (!write_attribute(id(), name, type.get(), space.get(), type.get(), &p)) {
    fail("cannot write attribute '" + name + "' of", "");
  }
}

void H5Object::set_attribute(const std::string& name, std::span<const double> values) {
  const hsize_t n = values.size();
  H5Id space(H5Screate_simple(1, &n, nullptr), H5Sclose);
  if (!write_attribute(id(), name, H5T_IEEE_F64LE, space.get(), H5T_NATIVE_DOUBLE, values.data())) {
    fail("cannot write attribute '" + name + "' of", "");
  }
}

void H5Object::set_attribute(const std::string& name, std::span<const std::int64_t> values) {
  const hsize_t n = values.size();
  H5Id space(H5Screate_simple(1, &n, nullptr), H5Sclose);
  if (!write_attribute(id(), name, H5T_STD_I64LE, space.get(), H5T_NATIVE_INT64, values.data())) {
    fail("cannot write attribute '" + name + "' of", "");
  }
}

void H5Object::set_attribute(const std::string& name, const std::vector<std::string>& values) {
  const hsize_t n = values.size();
  H5Id space(H5Screate_simple(1, &n, nullptr), H5Sclose);
  H5Id type = string_type();
  std::vector<const char*> ptrs;
  for (const auto& v : values) ptrs.push_back(v.c_str());
  if (!write_attribute(id(), name, type.get(), space.get(), type.get(), ptrs.data())) {
    fail("cannot write attribute '" + name + "' of", "");
  }
}

std::vector<std::string> H5Object::attribute_strings(const std::string& name) const {
  quiet_hdf5();
  H5Id attr(H5Aopen(id(), name.c_str(), H5P_DEFAULT), H5Aclose);
  if (!attr.valid()) fail("no attribute '" + name + "' on", "");
  H5Id type(H5Aget_type(attr.get()), H5Tclose);
  if (H5Tget_class(type.get()) != H5T_STRING || H5Tis_variable_str(type.get()) <= 0) {
    fail("attribute '" + name + "' is not a variable-length string array on", "");
  }
  H5Id space(H5Aget_space(attr.get()), H5Sclose);
  const hssize_t n = H5Sget_simple_extent_npoints(space.get());
  std::vector<char*> ptrs(static_cast<std::size_t>(std::max<hssize_t>(n, 0)), nullptr);
  H5Id mem = string_type();
  if (H5Aread(attr.get(), mem.get(), ptrs.data()) < 0) {
    fail("cannot read attribute '" + name + "' of", "");
  }
  std::vector<std::string> out;
  for (char* p : ptrs) {
    out.emplace_back(p != nullptr ? p : "");
    H5free_memory(p);
  }
  return out;
}

bool H5Object::has_attribute(const std::string& name) const {
  quiet_hdf5();
  const htri_t r = H5Aexists(id(), name.c_str());
  if (r < 0) fail("cannot query attribute '" + name + "' of", "");
  return r > 0;
}

namespace {
H5Id open_attribute(const H5Object& obj, const std::string& name) {
  quiet_hdf5();
  return H5Id(H5Aopen(obj.id(), name.c_str(), H5P_DEFAULT), H5Aclose);
}

std::size_t attribute_size(hid_t attr) {
  H5Id space(H5Aget_space(attr), H5Sclose);
  const hssize_t n = H5Sget_simple_extent_npoints(space.get());
  return n < 0 ? 0 : static_cast<std::size_t>(n);
}
}  // namespace

std::vector<double> H5Object::attribute_doubles(const std::string& name) const {
  H5Id attr = open_attribute(*this, name);
  if (!attr.valid()) fail("no attribute '" + name + "' on", "");
  std::vector<double> v(attribute_size(attr.get()));
  if (H5Aread(attr.get(), H5T_NATIVE_DOUBLE, v.data()) < 0) {
    fail("cannot read attribute '" + name + "' as numbers of", "");
  }
  return v;
}

std::vector<std::int64_t> H5Object::attribute_int64s(const std::string& name) const {
  H5Id attr = open_attribute(*this, name);
  if (!attr.valid()) fail("no attribute '" + name + "' on", "");
  H5Id type(H5Aget_type(attr.get()), H5Tclose);
  if (H5Tget_class(type.get()) != H5T_INTEGER) {
    fail("attribute '" + name + "' is not an integer on", "");
  }
  std::vector<std::int64_t> v(attribute_size(attr.get()));
  if (H5Aread(attr.get(), H5T_NATIVE_INT64, v.data()) < 0) {
    fail("cannot read attribute '" + name + "' of", "");
  }
  return v;
}

double H5Object::attribute_double(const std::string& name) const {
  const auto v = attribute_doubles(name);
  if (v.size() != 1) fail("attribute '" + name + "' is not a scalar on", "");
  return v[0];
}

std::int64_t H5Object::attribute_int64(const std::string& name) const {
  const auto v = attribute_int64s(name);
  if (v.size() != 1) fail("attribute '" + name + "' is not a scalar on", "");
  return v[0];
}

std::string H5Object::attribute_string(const std::string& name) const {
  H5Id attr = open_attribute(*this, name);
  if (!attr.valid()) fail("no attribute '" + name + "' on", "");
  H5Id type(H5Aget_type(attr.get()), H5Tclose);
  std::string out;
  const bool ok = read_string_with(
      type.get(), [&](hid_t mem, void* buf) { return H5Aread(attr.get(), mem, buf); }, out);
  if (!ok) fail("attribute '" + name + "' is not a readable string on", "");
  return out;
}

// ---- H5Dataset -----------------------------------------------------------------------------

std::vector<hsize_t> H5Dataset::shape() const {
  H5Id space(H5Dget_space(id()), H5Sclose);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0) fail("cannot read the shape of", "");
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
  return dims;
}

std::vector<double> H5Dataset::read_doubles() const {
  quiet_hdf5();
  std::vector<double> v(product(shape()));
  if (!v.empty() && H5Dread(id(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0) {
    fail("cannot read numbers from", "");
  }
  return v;
}

std::vector<std::int64_t> H5Dataset::read_int64s() const {
  quiet_hdf5();
  H5Id type(H5Dget_type(id()), H5Tclose);
  if (H5Tget_class(type.get()) != H5T_INTEGER) fail("not an integer dataset:", "");
  std::vector<std::int64_t> v(product(shape()));
  if (!v.empty() && H5Dread(id(), H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0) {
    fail("cannot read integers from", "");
  }
  return v;
}

std::string H5Dataset::read_string() const {
  quiet_hdf5();
  H5Id type(H5Dget_type(id()), H5Tclose);
  std::string out;
  const bool ok = read_string_with(
      type.get(),
      [&](hid_t mem, void* buf) { return H5Dread(id(), mem, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf); },
      out);
  if (!ok) fail("not a readable string dataset:", "");
  return out;
}

std::vector<double> H5Dataset::read_row_doubles(hsize_t row) const {
  quiet_hdf5();
  const std::vector<hsize_t> dims = shape();
  if (dims.empty() || row >= dims[0]) {
    fail("row " + std::to_string(row) + " is beyond the " +
             std::to_string(dims.empty() ? 0 : dims[0]) + " rows of",
         "");
  }
  std::vector<hsize_t> start(dims.size(), 0), count(dims);
  start[0] = row;
  count[0] = 1;
  H5Id file_space(H5Dget_space(id()), H5Sclose);
  H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(),
                      nullptr);
  H5Id mem_space(H5Screate_simple(static_cast<int>(count.size()), count.data(), nullptr), H5Sclose);
  std::vector<double> v(product(count));
  if (!v.empty() && H5Dread(id(), H5T_NATIVE_DOUBLE, mem_space.get(), file_space.get(), H5P_DEFAULT,
                            v.data()) < 0) {
    fail("cannot read row " + std::to_string(row) + " of", "");
  }
  return v;
}

void H5Dataset::append(std::span<const double> data, hsize_t rows) {
  append_raw(data.data(), H5T_NATIVE_DOUBLE, data.size(), rows);
}

void H5Dataset::append(std::span<const std::int64_t> data, hsize_t rows) {
  append_raw(data.data(), H5T_NATIVE_INT64, data.size(), rows);
}

void H5Dataset::append_raw(const void* data, hid_t mem_type, std::size_t count, hsize_t rows) {
  quiet_hdf5();
  std::vector<hsize_t> dims = shape();
  if (dims.empty()) fail("cannot append to scalar dataset", "");
  hsize_t inner = 1;
  for (std::size_t k = 1; k < dims.size(); ++k) inner *= dims[k];
  if (count != rows * inner) {
    fail("append of " + std::to_string(count) + " values is not " + std::to_string(rows) +
             " rows of " + std::to_string(inner) + " to",
         "");
  }
  if (rows == 0) return;
  const hsize_t start0 = dims[0];
  dims[0] += rows;
  if (H5Dset_extent(id(), dims.data()) < 0) fail("cannot extend", "");
  H5Id file_space(H5Dget_space(id()), H5Sclose);
  std::vector<hsize_t> start(dims.size(), 0), block(dims);
  start[0] = start0;
  block[0] = rows;
  H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start.data(), nullptr, block.data(),
                      nullptr);
  H5Id mem_space(H5Screate_simple(static_cast<int>(block.size()), block.data(), nullptr), H5Sclose);
  if (H5Dwrite(id(), mem_type, mem_space.get(), file_space.get(), H5P_DEFAULT, data) < 0) {
    fail("cannot append rows to", "");
  }
}

void H5Dataset::resize_rows(hsize_t rows) {
  quiet_hdf5();
  std::vector<hsize_t> dims = shape();
  if (dims.empty()) fail("cannot resize scalar dataset", "");
  dims[0] = rows;
  if (H5Dset_extent(id(), dims.data()) < 0) fail("cannot resize", "");
}

void H5Dataset::replace(std::span<const double> data, hsize_t rows) {
  resize_rows(0);
  append(data, rows);
}

void H5Dataset::replace(std::span<const std::int64_t> data, hsize_t rows) {
  resize_rows(0);
  append(data, rows);
}

// ---- H5Group -------------------------------------------------------------------------------

H5Group H5Group::create_group(const std::string& name) {
  quiet_hdf5();
  H5Id g(H5Gcreate2(id(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
  if (!g.valid()) fail("cannot create group", name);
  return H5Group(std::move(g), file_, child_path(name));
}

H5Group H5Group::open_group(const std::string& name) const {
  quiet_hdf5();
  H5Id g(H5Gopen2(id(), name.c_str(), H5P_DEFAULT), H5Gclose);
  if (!g.valid()) fail("cannot open group", name);
  return H5Group(std::move(g), file_, child_path(name));
}

H5Group H5Group::require_group(const std::string& name) {
  quiet_hdf5();
  if (contains(name)) return open_group(name);
  H5Id lcpl(H5Pcreate(H5P_LINK_CREATE), H5Pclose);
  H5Pset_create_intermediate_group(lcpl.get(), 1);
  H5Id g(H5Gcreate2(id(), name.c_str(), lcpl.get(), H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
  if (!g.valid()) fail("cannot create group", name);
  return H5Group(std::move(g), file_, child_path(name));
}

bool H5Group::contains(const std::string& name) const {
  quiet_hdf5();
  // H5Lexists needs each intermediate link to exist, so walk the path one component at a time.
  std::string prefix;
  std::size_t pos = 0;
  while (pos <= name.size()) {
    const std::size_t next = name.find('/', pos);
    const std::string part =
        name.substr(pos, next == std::string::npos ? std::string::npos : next - pos);
    if (!part.empty()) {
      prefix += (prefix.empty() ? "" : "/") + part;
      const htri_t r = H5Lexists(id(), prefix.c_str(), H5P_DEFAULT);
      if (r <= 0) {
        H5Eclear2(H5E_DEFAULT);
        return false;
      }
    }
    if (next == std::string::npos) break;
    pos = next + 1;
  }
  return !prefix.empty();
}

namespace {
herr_t collect_name(hid_t, const char* name, const H5L_info_t*, void* out) {
  static_cast<std::vector<std::string>*>(out)->emplace_back(name);
  return 0;
}
}  // namespace

std::vector<std::string> H5Group::members() const {
  quiet_hdf5();
  std::vector<std::string> names;
  if (H5Literate(id(), H5_INDEX_NAME, H5_ITER_INC, nullptr, collect_name, &names) < 0) {
    fail("cannot list members of", "");
  }
  return names;
}

bool H5Group::is_group(const std::string& name) const {
  if (!contains(name)) return false;
  H5O_info_t info;
  if (H5Oget_info_by_name(id(), name.c_str(), &info, H5P_DEFAULT) < 0) {
    fail("cannot inspect", name);
  }
  return info.type == H5O_TYPE_GROUP;
}

void H5Group::remove(const std::string& name) {
  quiet_hdf5();
  if (H5Ldelete(id(), name.c_str(), H5P_DEFAULT) < 0) fail("cannot remove", name);
}

H5Dataset H5Group::write_raw(const std::string& name, const void* data, std::size_t count,
                             hid_t mem_type, hid_t file_type, const std::vector<hsize_t>& shape,
                             const DatasetOptions& options) {
  quiet_hdf5();
  if (count != product(shape)) {
    fail("dataset has " + std::to_string(count) + " values but its shape holds " +
             std::to_string(product(shape)) + ":",
         name);
  }
  H5Id space(shape.empty()
                 ? H5Screate(H5S_SCALAR)
                 : H5Screate_simple(static_cast<int>(shape.size()), shape.data(), nullptr),
             H5Sclose);
  H5Id dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
  const bool chunked =
      !shape.empty() && count > 0 && (!options.chunk.empty() || options.deflate_level > 0);
  if (chunked) {
    std::vector<hsize_t> chunk =
        options.chunk.empty() ? default_chunk(shape, H5Tget_size(file_type)) : options.chunk;
    if (chunk.size() != shape.size()) fail("chunk rank differs from dataset rank:", name);
    for (std::size_t k = 0; k < chunk.size(); ++k) {
      chunk[k] = std::clamp<hsize_t>(chunk[k], 1, shape[k]);
    }
    if (H5Pset_chunk(dcpl.get(), static_cast<int>(chunk.size()), chunk.data()) < 0) {
      fail("invalid chunk shape for", name);
    }
    if (options.deflate_level > 0) {
      H5Pset_shuffle(dcpl.get());
      H5Pset_deflate(dcpl.get(), static_cast<unsigned>(std::min(options.deflate_level, 9)));
    }
  }
  H5Id d(
      H5Dcreate2(id(), name.c_str(), file_type, space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT),
      H5Dclose);
  if (!d.valid()) fail("cannot create dataset", name);
  if (count > 0 && H5Dwrite(d.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0) {
    fail("cannot write dataset", name);
  }
  return H5Dataset(std::move(d), file_, child_path(name));
}

H5Dataset H5Group::write(const std::string& name, std::span<const double> data,
                         const std::vector<hsize_t>& shape, const DatasetOptions& options) {
  return write_raw(name, data.data(), data.size(), H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE, shape,
                   options);
}

H5Dataset H5Group::write(const std::string& name, std::span<const std::int64_t> data,
                         const std::vector<hsize_t>& shape, const DatasetOptions& options) {
  return write_raw(name, data.data(), data.size(), H5T_NATIVE_INT64, H5T_STD_I64LE, shape, options);
}

H5Dataset H5Group::write_scalar(const std::string& name, double value) {
  return write(name, std::span<const double>(&value, 1), {});
}

H5Dataset H5Group::write_scalar(const std::string& name, std::int64_t value) {
  return write(name, std::span<const std::int64_t>(&value, 1), {});
}

H5Dataset H5Group::write_string(const std::string& name, const std::string& value) {
  quiet_hdf5();
  H5Id space(H5Screate(H5S_SCALAR), H5Sclose);
  H5Id type = string_type();
  H5Id d(H5Dcreate2(id(), name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT,
                    H5P_DEFAULT),
         H5Dclose);
  if (!d.valid()) fail("cannot create string dataset", name);
  const char* p = value.c_str();
  if (H5Dwrite(d.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, &p) < 0) {
    fail("cannot write string dataset", name);
  }
  return H5Dataset(std::move(d), file_, child_path(name));
}

H5Dataset H5Group::create_extendable(const std::string& name, ElementType type,
                                     const std::vector<hsize_t>& inner_shape, hsize_t chunk_rows,
                                     int deflate_level) {
  quiet_hdf5();
  std::vector<hsize_t> dims{0}, maxdims{H5S_UNLIMITED}, chunk{std::max<hsize_t>(chunk_rows, 1)};
  for (hsize_t n : inner_shape) {
    dims.push_back(n);
    maxdims.push_back(n);
    chunk.push_back(std::max<hsize_t>(n, 1));
  }
  H5Id space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), maxdims.data()),
             H5Sclose);
  H5Id dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
  H5Pset_chunk(dcpl.get(), static_cast<int>(chunk.size()), chunk.data());
  if (deflate_level > 0) {
    H5Pset_shuffle(dcpl.get());
    H5Pset_deflate(dcpl.get(), static_cast<unsigned>(std::min(deflate_level, 9)));
  }
  const hid_t file_type = type == ElementType::kDouble ? H5T_IEEE_F64LE : H5T_STD_I64LE;
  H5Id d(
      H5Dcreate2(id(), name.c_str(), file_type, space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT),
      H5Dclose);
  if (!d.valid()) fail("cannot create extendable dataset", name);
  return H5Dataset(std::move(d), file_, child_path(name));
}

H5Dataset H5Group::open_dataset(const std::string& name) const {
  quiet_hdf5();
  H5Id d(H5Dopen2(id(), name.c_str(), H5P_DEFAULT), H5Dclose);
  if (!d.valid()) fail("cannot open dataset", name);
  return H5Dataset(std::move(d), file_, child_path(name));
}

// ---- H5File --------------------------------------------------------------------------------

namespace {
// File access: close every open object with the file, so close() really closes it.
H5Id strong_close_fapl() {
  H5Id fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
  H5Pset_fclose_degree(fapl.get(), H5F_CLOSE_STRONG);
  return fapl;
}

// For writing: no data sieve buffer. HDF5 1.10 keeps small contiguous writes there and drops
// the error when writing them out fails (a full disk), so H5Dwrite succeeded and the data was
// lost; without it the write itself fails. The file's bytes are the same.
H5Id writing_fapl() {
  H5Id fapl = strong_close_fapl();
  H5Pset_sieve_buf_size(fapl.get(), 0);
  return fapl;
}
}  // namespace

H5File H5File::create(const std::string& path) {
  quiet_hdf5();
  unwritten_data().erase(path);  // of an earlier file of that name
  H5Id fapl = writing_fapl();
  H5Id f(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get()), H5Fclose);
  if (!f.valid()) fail_io("cannot create HDF5 file", "", path);
  return H5File(std::move(f), path, "/");
}

H5File H5File::open_read_only(const std::string& path) {
  quiet_hdf5();
  H5Id fapl = strong_close_fapl();
  H5Id f(H5Fopen(path.c_str(), H5F_ACC_RDONLY, fapl.get()), H5Fclose);
  if (!f.valid()) fail_io("cannot open HDF5 file for reading", "", path);
  return H5File(std::move(f), path, "/");
}

H5File H5File::open_read_write(const std::string& path) {
  quiet_hdf5();
  H5Id fapl = writing_fapl();
  H5Id f(H5Fopen(path.c_str(), H5F_ACC_RDWR, fapl.get()), H5Fclose);
  if (!f.valid()) fail_io("cannot open HDF5 file for writing", "", path);
  return H5File(std::move(f), path, "/");
}

namespace {
// Throws when a dataset of `file` could not write its data on closing (see unwritten_data).
void check_unwritten_data(const std::string& file) {
  const auto it = unwritten_data().find(file);
  if (it == unwritten_data().end()) return;
  const bool no_space = it->second;
  unwritten_data().erase(it);
  const std::string what = "data of a dataset could not be written";
  throw Error(Code::kIo,
              no_space ? std::string(kNoSpaceLeft) + " (the file system holding '" + file +
                             "' is full): " + what
                       : what + " in file '" + file + "'",
              Where{.model = "hdf5"});
}
}  // namespace

void H5File::flush() {
  if (H5Fflush(id(), H5F_SCOPE_GLOBAL) < 0) fail("cannot flush", "");
  check_unwritten_data(file_);
}

void H5File::close() {
  if (!id_.valid()) return;
  // Flush first: when that fails (a full disk), HDF5 could not close the file either, so its
  // remaining writes are discarded (the file is lost anyway) and the close then succeeds.
  unsigned intent = 0;
  if (H5Fget_intent(id(), &intent) >= 0 && (intent & H5F_ACC_RDWR) != 0) {
    std::optional<Error> flush_error;
    try {
      if (H5Fflush(id(), H5F_SCOPE_GLOBAL) < 0) fail_io("cannot flush HDF5 file", "", file_);
      check_unwritten_data(file_);
    } catch (const Error& e) {
      flush_error = e;
    }
    if (!flush_error) {
      // The id is released whether or not the close succeeded; do not close it again.
      if (H5Fclose(id_.release()) < 0) fail_io("cannot close (flush) HDF5 file", "", file_);
      return;
    }
    discard_further_writes(id());
    H5Fclose(id_.release());
    H5Eclear2(H5E_DEFAULT);
    throw *flush_error;
  }
  // The id is released whether or not the close succeeded; do not close it again.
  const herr_t r = H5Fclose(id_.release());
  if (r < 0) fail_io("cannot close (flush) HDF5 file", "", file_);
}

void H5File::abandon() noexcept {
  if (!id_.valid()) return;
  unwritten_data().erase(file_);
  discard_further_writes(id());
  H5Fclose(id_.release());
  H5Eclear2(H5E_DEFAULT);
}

bool is_no_space_left(const Error& e) {
  return e.code() == Code::kIo &&
         std::string_view(e.what()).find(kNoSpaceLeft) != std::string_view::npos;
}

// ---- AtomicFile ----------------------------------------------------------------------------

AtomicFile::AtomicFile(std::string final_path)
    : final_path_(std::move(final_path)),
      temp_path_(final_path_ + ".tmp-" + std::to_string(::getpid())),
      file_(H5File::create(temp_path_)) {}

namespace {
std::string renamed_for_adoption(const std::string& from, const std::string& to) {
  std::error_code ec;
  if (from != to) std::filesystem::rename(from, to, ec);
  if (ec) {
    throw Error(Code::kIo, "cannot adopt partial file '" + from + "': " + ec.message(),
                Where{.model = "hdf5"});
  }
  return to;
}
}  // namespace

AtomicFile::AtomicFile(std::string final_path, const std::string& partial_path)
    : final_path_(std::move(final_path)),
      temp_path_(final_path_ + ".tmp-" + std::to_string(::getpid())),
      file_(H5File::open_read_write(renamed_for_adoption(partial_path, temp_path_))) {}

std::vector<std::string> AtomicFile::partial_files(const std::string& final_path) {
  namespace fs = std::filesystem;
  const fs::path p(final_path);
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  const std::string prefix = p.filename().string() + ".tmp-";
  std::vector<std::string> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind(prefix, 0) == 0 && e.is_regular_file()) {
      out.push_back((p.has_parent_path() ? (dir / name) : fs::path(name)).string());
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

AtomicFile::~AtomicFile() { abandon(); }

void AtomicFile::abandon() noexcept {
  if (committed_ || abandoned_) return;
  file_.abandon();
  std::error_code ec;
  std::filesystem::remove(temp_path_, ec);
  abandoned_ = true;
}

bool AtomicFile::keep_partial() noexcept {
  if (committed_ || abandoned_) return false;
  try {
    file_.close();
  } catch (...) {
    abandon();
    return false;
  }
  committed_ = true;  // nothing more to do with it here: the destructor leaves it alone
  return true;
}

void AtomicFile::commit_to(const std::string& path) {
  if (committed_ || abandoned_) {
    throw Error(Code::kInternal, "AtomicFile::commit after commit or abandon: " + final_path_);
  }
  file_.close();
  std::error_code ec;
  std::filesystem::rename(temp_path_, path, ec);
  if (ec) {
    throw Error(Code::kIo, "cannot rename '" + temp_path_ + "' to '" + path + "': " + ec.message(),
                Where{.model = "hdf5"});
  }
  committed_ = true;
}

}  // namespace magbrush
