#include "scene/ply.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <future>
#include <limits>
#include <optional>
#include <span>
#include <sstream>
#include <string>
#include <string_view>

#include "common/error.h"
#include "scene/sha256.h"

namespace wbvh {
namespace {

// The data section is read in place with memcpy, so the host must match it.
static_assert(std::endian::native == std::endian::little);

constexpr std::string_view kConvertHint =
    "convert with `python -m harness scenes import FILE` (writes binary little-endian)";

template <class... Parts>
[[noreturn]] void fail(const Parts&... parts) {
  std::ostringstream message;
  (message << ... << parts);
  throw Error(message.str());
}

// Read-only mapping of a whole file: the parser reads it in place, and the
// hash runs over the same pages concurrently.
class MappedFile {
 public:
  MappedFile(const std::filesystem::path& path, const std::string& name) {
    // O_NONBLOCK: a FIFO is refused below instead of waiting for a writer.
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
    if (fd < 0) fail(name, ": cannot open: ", std::strerror(errno));
    struct stat info {};
    const bool regular = ::fstat(fd, &info) == 0 && S_ISREG(info.st_mode);
    void* data = MAP_FAILED;
    if (regular && info.st_size > 0)
      data = ::mmap(nullptr, info.st_size, PROT_READ, MAP_PRIVATE | MAP_POPULATE, fd, 0);
    const int map_errno = errno;
    ::close(fd);  // the mapping stays valid without the descriptor
    if (!regular) fail(name, ": not a regular file");
    if (info.st_size == 0) fail(name, ": empty file (not a PLY file)");
    if (data == MAP_FAILED) fail(name, ": cannot map: ", std::strerror(map_errno));
    ::madvise(data, info.st_size, MADV_SEQUENTIAL);
    data_ = static_cast<const std::byte*>(data);
    size_ = static_cast<std::size_t>(info.st_size);
  }
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;
  ~MappedFile() { ::munmap(const_cast<std::byte*>(data_), size_); }

  std::span<const std::byte> bytes() const { return {data_, size_}; }

 private:
  const std::byte* data_ = nullptr;
  std::size_t size_ = 0;
};

// ---------------------------------------------------------------------------
// Header

enum class Scalar { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

struct ScalarName {
  std::string_view name;
  Scalar type;
};
// Both the original PLY names and the sized aliases.
constexpr ScalarName kScalarNames[] = {
    {"char", Scalar::kInt8},     {"int8", Scalar::kInt8},       {"uchar", Scalar::kUint8},
    {"uint8", Scalar::kUint8},   {"short", Scalar::kInt16},     {"int16", Scalar::kInt16},
    {"ushort", Scalar::kUint16}, {"uint16", Scalar::kUint16},   {"int", Scalar::kInt32},
    {"int32", Scalar::kInt32},   {"uint", Scalar::kUint32},     {"uint32", Scalar::kUint32},
    {"float", Scalar::kFloat32}, {"float32", Scalar::kFloat32}, {"double", Scalar::kFloat64},
    {"float64", Scalar::kFloat64},
};

std::optional<Scalar> parse_scalar(std::string_view name) {
  for (const auto& entry : kScalarNames)
    if (entry.name == name) return entry.type;
  return std::nullopt;
}

std::size_t scalar_size(Scalar type) {
  switch (type) {
    case Scalar::kInt8:
    case Scalar::kUint8: return 1;
    case Scalar::kInt16:
    case Scalar::kUint16: return 2;
    case Scalar::kInt32:
    case Scalar::kUint32:
    case Scalar::kFloat32: return 4;
    case Scalar::kFloat64: return 8;
  }
  return 0;
}

struct Property {
  std::string name;
  Scalar type;                       // the item type for a list
  std::optional<Scalar> list_count;  // set for list properties
};

struct Element {
  std::string name;
  std::uint64_t count = 0;
  std::vector<Property> properties;
};

struct Header {
  std::vector<Element> elements;  // in file order; "vertex" precedes "face"
  std::size_t data_offset = 0;    // first byte after "end_header\n"
};

std::vector<std::string_view> split_words(std::string_view line) {
  std::vector<std::string_view> words;
  std::size_t pos = 0;
  while (true) {
    pos = line.find_first_not_of(" \t", pos);
    if (pos == std::string_view::npos) return words;
    const std::size_t stop = std::min(line.find_first_of(" \t", pos), line.size());
    words.push_back(line.substr(pos, stop - pos));
    pos = stop;
  }
}

Header parse_header(std::span<const std::byte> bytes, const std::string& name) {
  const std::string_view text(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  std::size_t pos = 0;
  int line_number = 0;
  auto next_line = [&]() -> std::optional<std::string_view> {
    if (pos >= text.size()) return std::nullopt;
    const std::size_t newline = text.find('\n', pos);
    const std::size_t stop = newline == std::string_view::npos ? text.size() : newline;
    std::string_view line = text.substr(pos, stop - pos);
    pos = stop + 1;
    ++line_number;
    if (line.ends_with('\r')) line.remove_suffix(1);
    return line;
  };
  auto header_error = [&](const auto&... parts) { fail(name, ": header line ", line_number, ": ", parts...); };

  if (next_line() != "ply") fail(name, ": not a PLY file (does not start with 'ply')");
  Header header;
  bool have_format = false;
  while (true) {
    const auto line = next_line();
    if (!line) fail(name, ": PLY header has no end_header line");
    const auto words = split_words(*line);
    if (words.empty() || words[0] == "comment" || words[0] == "obj_info") continue;
    if (words[0] == "end_header") break;
    if (words[0] == "format") {
      if (words.size() != 3) header_error("expected 'format binary_little_endian 1.0'");
      if (words[1] == "ascii") fail(name, ": ASCII PLY is not supported: ", kConvertHint);
      if (words[1] == "binary_big_endian")
        fail(name, ": binary big-endian PLY is not supported: ", kConvertHint);
      if (words[1] != "binary_little_endian") header_error("unknown format '", words[1], "'");
      if (words[2] != "1.0") header_error("unsupported PLY version '", words[2], "'");
      have_format = true;
    } else if (words[0] == "element") {
      if (words.size() != 3) header_error("expected 'element NAME COUNT'");
      Element element{std::string(words[1]), 0, {}};
      const auto [end, ec] = std::from_chars(words[2].begin(), words[2].end(), element.count);
      if (ec != std::errc() || end != words[2].end()) header_error("bad element count '", words[2], "'");
      for (const auto& other : header.elements)
        if (other.name == element.name) header_error("element '", element.name, "' declared twice");
      header.elements.push_back(std::move(element));
    } else if (words[0] == "property") {
      if (header.elements.empty()) header_error("property before any element");
      const bool list = words.size() == 5 && words[1] == "list";
      if (!list && words.size() != 3)
        header_error("expected 'property TYPE NAME' or 'property list COUNT_TYPE ITEM_TYPE NAME'");
      Property property{std::string(words.back()), Scalar::kInt8, std::nullopt};
      const auto item_type = parse_scalar(words[list ? 3 : 1]);
      if (!item_type) header_error("unknown property type '", words[list ? 3 : 1], "'");
      property.type = *item_type;
      if (list) {
        property.list_count = parse_scalar(words[2]);
        if (!property.list_count) header_error("unknown list count type '", words[2], "'");
      }
      Element& element = header.elements.back();
      for (const auto& other : element.properties)
        if (other.name == property.name)
          header_error("property '", property.name, "' declared twice in element '", element.name, "'");
      element.properties.push_back(std::move(property));
    } else {
      header_error("unexpected '", words[0], "'");
    }
  }
  if (!have_format) fail(name, ": PLY header has no format line");

  auto position = [&](std::string_view element_name) {
    return std::find_if(header.elements.begin(), header.elements.end(),
                        [&](const Element& e) { return e.name == element_name; });
  };
  const auto vertex = position("vertex"), face = position("face");
  if (vertex == header.elements.end()) fail(name, ": no 'vertex' element");
  if (face == header.elements.end()) fail(name, ": no 'face' element");
  if (face < vertex) fail(name, ": the 'face' element must come after the 'vertex' element");
  if (face->count == 0) fail(name, ": no faces (element 'face' has count 0)");
  header.data_offset = std::min(pos, text.size());
  return header;
}

// ---------------------------------------------------------------------------
// Data

struct Vec3 {
  float x, y, z;
};

// The data section not yet consumed.
struct Cursor {
  const std::byte* at;
  const std::byte* end;
  std::size_t remaining() const { return static_cast<std::size_t>(end - at); }
};

// Bytes per element of an element made of scalars only.
std::size_t fixed_stride(const Element& element, const std::string& name) {
  std::size_t stride = 0;
  for (const auto& property : element.properties) {
    if (property.list_count)
      fail(name, ": ", element.name, " property '", property.name,
           "' is a list: only fixed-size elements are supported here");
    stride += scalar_size(property.type);
  }
  return stride;
}

// Consumes `count` elements of `stride` bytes, returning their start.
const std::byte* take_fixed(const Element& element, std::size_t stride, Cursor& cursor,
                            const std::string& name) {
  const std::byte* start = cursor.at;
  if (stride == 0) return start;
  const std::uint64_t available = cursor.remaining() / stride;
  if (element.count > available)
    fail(name, ": ", element.name, " ", available, ": truncated (file ends after ", available, " of ",
         element.count, " ", element.name, " elements)");
  cursor.at += element.count * stride;
  return start;
}

// The vertex element, read in place from the mapping: copying it out would
// cost a pass over memory for no gain, whatever the vertex layout.
struct VertexTable {
  const std::byte* data = nullptr;
  std::size_t stride = 0;
  std::size_t offset[3] = {};  // of x, y, z within a vertex
  std::uint64_t count = 0;

  Vec3 operator[](std::uint64_t index) const {
    const std::byte* vertex = data + index * stride;
    Vec3 v;
    std::memcpy(&v.x, vertex + offset[0], 4);
    std::memcpy(&v.y, vertex + offset[1], 4);
    std::memcpy(&v.z, vertex + offset[2], 4);
    return v;
  }
};

VertexTable read_vertices(const Element& element, Cursor& cursor, const std::string& name) {
  VertexTable table;
  table.stride = fixed_stride(element, name);
  bool found[3] = {};
  std::size_t offset = 0;
  for (const auto& property : element.properties) {
    const auto axis = std::string_view("xyz").find(property.name);
    if (property.name.size() == 1 && axis != std::string_view::npos) {
      if (property.type != Scalar::kFloat32)
        fail(name, ": vertex property '", property.name, "' must be float (float32)");
      table.offset[axis] = offset;
      found[axis] = true;
    }
    offset += scalar_size(property.type);
  }
  for (int axis = 0; axis < 3; ++axis)
    if (!found[axis]) fail(name, ": vertex element has no property '", "xyz"[axis], "'");

  table.data = take_fixed(element, table.stride, cursor, name);
  table.count = element.count;
  for (std::uint64_t i = 0; i < table.count; ++i) {
    const Vec3 v = table[i];
    if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z))
      fail(name, ": vertex ", i, ": coordinate is not finite (", v.x, " ", v.y, " ", v.z, ")");
  }
  return table;
}

// Where the index list sits among the face's (otherwise scalar) properties.
struct FaceLayout {
  std::size_t prefix = 0;  // bytes of scalar properties before the list
  std::size_t suffix = 0;  // and after it
  Scalar count_type = Scalar::kUint8;
  Scalar index_type = Scalar::kInt32;
};

FaceLayout face_layout(const Element& element, const std::string& name) {
  const auto list = std::find_if(element.properties.begin(), element.properties.end(), [](const Property& p) {
    return p.list_count && (p.name == "vertex_indices" || p.name == "vertex_index");
  });
  if (list == element.properties.end()) fail(name, ": face element has no list property 'vertex_indices'");
  FaceLayout layout;
  for (auto property = element.properties.begin(); property != element.properties.end(); ++property) {
    if (property == list) continue;
    if (property->list_count)
      fail(name, ": face property '", property->name, "' is a list: only the vertex index list may be one");
    (property < list ? layout.prefix : layout.suffix) += scalar_size(property->type);
  }
  if (*list->list_count == Scalar::kFloat32 || *list->list_count == Scalar::kFloat64)
    fail(name, ": face list '", list->name, "' has a floating-point count type");
  if (list->type != Scalar::kInt32 && list->type != Scalar::kUint32)
    fail(name, ": face list '", list->name, "' must have int or uint indices");
  layout.count_type = *list->list_count;
  layout.index_type = list->type;
  return layout;
}

// Appends triangles while tracking their bounds and zero-area count.
struct TriangleSink {
  std::vector<gpu::Triangle>& triangles;
  std::size_t degenerate = 0;
  Vec3 lo{std::numeric_limits<float>::infinity(), std::numeric_limits<float>::infinity(),
          std::numeric_limits<float>::infinity()};
  Vec3 hi{-lo.x, -lo.y, -lo.z};

  void add(const Vec3& a, const Vec3& b, const Vec3& c) {
    triangles.push_back({a.x, a.y, a.z, b.x, b.y, b.z, c.x, c.y, c.z});
    lo = {std::min({lo.x, a.x, b.x, c.x}), std::min({lo.y, a.y, b.y, c.y}), std::min({lo.z, a.z, b.z, c.z})};
    hi = {std::max({hi.x, a.x, b.x, c.x}), std::max({hi.y, a.y, b.y, c.y}), std::max({hi.z, a.z, b.z, c.z})};
    // In double, the edge differences and products of float inputs are
    // (nearly) exact, so only truly collinear vertices give a zero normal.
    const double e1x = double(b.x) - a.x, e1y = double(b.y) - a.y, e1z = double(b.z) - a.z;
    const double e2x = double(c.x) - a.x, e2y = double(c.y) - a.y, e2z = double(c.z) - a.z;
    const double nx = e1y * e2z - e1z * e2y, ny = e1z * e2x - e1x * e2z, nz = e1x * e2y - e1y * e2x;
    if (nx == 0 && ny == 0 && nz == 0) ++degenerate;
  }
};

// One instantiation per (count, index) type pair, so the per-face loop has no
// type dispatch; the usual (uchar, int) triangle layout is just one of them.
template <class Count, class Index>
void read_faces(const Element& element, const FaceLayout& layout, const VertexTable& vertices,
                Cursor& cursor, TriangleSink& sink, const std::string& name) {
  const std::size_t head = layout.prefix + sizeof(Count);
  for (std::uint64_t face = 0; face < element.count; ++face) {
    auto truncated = [&] { fail(name, ": face ", face, ": truncated (file ends inside this face)"); };
    if (cursor.remaining() < head) truncated();
    Count raw_count;
    std::memcpy(&raw_count, cursor.at + layout.prefix, sizeof(Count));
    cursor.at += head;
    const std::int64_t corners = raw_count;
    if (corners < 3) fail(name, ": face ", face, ": ", corners, " vertex indices (a face needs at least 3)");
    const std::size_t remaining = cursor.remaining();
    if (remaining < layout.suffix || (remaining - layout.suffix) / sizeof(Index) < std::uint64_t(corners))
      truncated();
    auto corner = [&](std::int64_t k) {
      Index raw_index;
      std::memcpy(&raw_index, cursor.at + k * sizeof(Index), sizeof(Index));
      const std::int64_t index = raw_index;
      if (index < 0 || std::uint64_t(index) >= vertices.count)
        fail(name, ": face ", face, ": vertex index ", index, " out of range (vertex count ", vertices.count,
             ")");
      return vertices[index];
    };
    const Vec3 first = corner(0);
    for (std::int64_t k = 2; k < corners; ++k) sink.add(first, corner(k - 1), corner(k));  // fan
    cursor.at += corners * sizeof(Index) + layout.suffix;
  }
}

template <class Index, class... Args>
void read_faces_with_index(Scalar count_type, Args&... args) {
  switch (count_type) {
    case Scalar::kInt8: return read_faces<std::int8_t, Index>(args...);
    case Scalar::kUint8: return read_faces<std::uint8_t, Index>(args...);
    case Scalar::kInt16: return read_faces<std::int16_t, Index>(args...);
    case Scalar::kUint16: return read_faces<std::uint16_t, Index>(args...);
    case Scalar::kInt32: return read_faces<std::int32_t, Index>(args...);
    case Scalar::kUint32: return read_faces<std::uint32_t, Index>(args...);
    case Scalar::kFloat32:
    case Scalar::kFloat64: break;  // rejected by face_layout
  }
}

}  // namespace

Mesh load_ply(const std::filesystem::path& path) {
  const std::string name = path.string();
  const MappedFile file(path, name);
  const auto bytes = file.bytes();
  auto sha256 = std::async(std::launch::async, [bytes] { return sha256_hex(bytes); });

  const Header header = parse_header(bytes, name);
  Cursor cursor{bytes.data() + header.data_offset, bytes.data() + bytes.size()};
  Mesh mesh;
  mesh.path = name;
  TriangleSink sink{mesh.triangles};
  VertexTable vertices;
  for (const Element& element : header.elements) {
    if (element.name == "vertex") {
      vertices = read_vertices(element, cursor, name);
    } else if (element.name == "face") {
      const FaceLayout layout = face_layout(element, name);
      // A face takes at least this many bytes, which bounds the reservation
      // even when the header's count is absurd.
      const std::size_t min_face_bytes = layout.prefix + layout.suffix + scalar_size(layout.count_type) +
                                         3 * scalar_size(layout.index_type);
      mesh.triangles.reserve(std::min<std::uint64_t>(element.count, cursor.remaining() / min_face_bytes));
      if (layout.index_type == Scalar::kInt32)
        read_faces_with_index<std::int32_t>(layout.count_type, element, layout, vertices, cursor, sink, name);
      else
        read_faces_with_index<std::uint32_t>(layout.count_type, element, layout, vertices, cursor, sink, name);
    } else {
      take_fixed(element, fixed_stride(element, name), cursor, name);
    }
  }
  if (cursor.remaining() != 0)
    fail(name, ": ", cursor.remaining(),
         " trailing bytes after the last element (file is longer than its header says)");

  mesh.degenerate = sink.degenerate;
  mesh.bounds = {sink.lo.x, sink.lo.y, sink.lo.z, sink.hi.x, sink.hi.y, sink.hi.z};
  mesh.sha256 = sha256.get();
  return mesh;
}

void write_ply(const std::filesystem::path& path, const std::vector<gpu::Triangle>& triangles) {
  const std::uint64_t vertex_count = 3 * std::uint64_t(triangles.size());
  if (vertex_count > std::uint64_t(std::numeric_limits<std::int32_t>::max()))
    fail(path.string(), ": too many triangles for int vertex indices");
  const std::string header = "ply\nformat binary_little_endian 1.0\ncomment written by wbvh\nelement vertex " +
                             std::to_string(vertex_count) +
                             "\nproperty float x\nproperty float y\nproperty float z\nelement face " +
                             std::to_string(triangles.size()) +
                             "\nproperty list uchar int vertex_indices\nend_header\n";
  constexpr std::size_t kFaceBytes = 1 + 3 * sizeof(std::int32_t);
  // A Triangle is its three vertices' x y z in order: exactly the vertex section.
  const std::size_t vertex_bytes = triangles.size() * sizeof(gpu::Triangle);
  std::vector<std::byte> body(vertex_bytes + triangles.size() * kFaceBytes);
  std::memcpy(body.data(), triangles.data(), vertex_bytes);
  std::byte* face = body.data() + vertex_bytes;
  for (std::int32_t first = 0; first < std::int32_t(vertex_count); first += 3, face += kFaceBytes) {
    const std::int32_t corners[3] = {first, first + 1, first + 2};
    face[0] = std::byte{3};
    std::memcpy(face + 1, corners, sizeof(corners));
  }
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(header.data(), std::streamsize(header.size()));
  out.write(reinterpret_cast<const char*>(body.data()), std::streamsize(body.size()));
  out.close();
  if (!out) fail(path.string(), ": cannot write: ", std::strerror(errno));
}

}  // namespace wbvh
