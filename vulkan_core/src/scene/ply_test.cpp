#include "scene/ply.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "common/error.h"
#include "scene/sha256.h"

namespace wbvh {
namespace {

// PLY file contents built piece by piece: header text, then little-endian values.
struct PlyBytes {
  std::string bytes;
  PlyBytes& text(std::string_view s) {
    bytes += s;
    return *this;
  }
  template <class T>
  PlyBytes& put(T value) {
    bytes.append(reinterpret_cast<const char*>(&value), sizeof(value));
    return *this;
  }
  PlyBytes& vertex(float x, float y, float z) { return put(x).put(y).put(z); }
  PlyBytes& unit_vertices() { return vertex(0, 0, 0).vertex(1, 0, 0).vertex(0, 1, 0); }
  PlyBytes& triangle(std::int32_t a, std::int32_t b, std::int32_t c) {
    return put<std::uint8_t>(3).put(a).put(b).put(c);
  }
};

constexpr std::string_view kXyz = "property float x\nproperty float y\nproperty float z\n";
constexpr std::string_view kIndexList = "property list uchar int vertex_indices\n";

PlyBytes header(int vertices, int faces, std::string_view vertex_properties = kXyz,
                std::string_view face_properties = kIndexList) {
  PlyBytes ply;
  ply.text("ply\nformat binary_little_endian 1.0\nelement vertex " + std::to_string(vertices) + "\n")
      .text(vertex_properties)
      .text("element face " + std::to_string(faces) + "\n")
      .text(face_properties)
      .text("end_header\n");
  return ply;
}

// The smallest valid mesh: one triangle in the z = 0 plane.
PlyBytes one_triangle() { return header(3, 1).unit_vertices().triangle(0, 1, 2); }

class PlyTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::path(::testing::TempDir()) /
           ("wbvh_ply_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::filesystem::path write(const std::string& bytes, const std::string& file = "scene.ply") {
    const auto path = dir_ / file;
    std::ofstream(path, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size()));
    return path;
  }

  // load_ply must fail with a message naming the file and containing `expected`.
  void expect_error(const std::string& bytes, const std::string& expected) {
    const auto path = write(bytes);
    try {
      load_ply(path);
      ADD_FAILURE() << "no error, expected: " << expected;
    } catch (const Error& e) {
      const std::string message = e.what();
      EXPECT_TRUE(message.starts_with(path.string() + ": ")) << message;
      EXPECT_NE(message.find(expected), std::string::npos) << message;
    }
  }

  std::filesystem::path dir_;
};

bool same_triangles(std::span<const gpu::Triangle> a, std::span<const gpu::Triangle> b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size_bytes()) == 0;
}

TEST_F(PlyTest, WritePlyRoundTrips) {
  const std::vector<gpu::Triangle> triangles = {
      {0, 0, 0, 1, 0, 0, 0, 1, 0},
      {-2.5f, 1, 3, 4, -1.25f, 0.5f, 1e-3f, 7, -8},
      {1, 1, 1, 2, 2, 2, 3, 3, 3},  // collinear: degenerate
  };
  const auto path = dir_ / "round_trip.ply";
  write_ply(path, triangles);
  const Mesh mesh = load_ply(path);
  EXPECT_EQ(mesh.path, path.string());
  EXPECT_TRUE(same_triangles(mesh.triangles, triangles));
  EXPECT_EQ(mesh.degenerate, 1u);
  EXPECT_EQ(mesh.bounds.min_x, -2.5f);
  EXPECT_EQ(mesh.bounds.min_y, -1.25f);
  EXPECT_EQ(mesh.bounds.min_z, -8.0f);
  EXPECT_EQ(mesh.bounds.max_x, 4.0f);
  EXPECT_EQ(mesh.bounds.max_y, 7.0f);
  EXPECT_EQ(mesh.bounds.max_z, 3.0f);

  std::ifstream in(path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(mesh.sha256, sha256_hex(std::as_bytes(std::span(bytes))));
}

TEST_F(PlyTest, Sha256MatchesKnownDigest) {
  const std::string abc = "abc";
  EXPECT_EQ(sha256_hex(std::as_bytes(std::span(abc))),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

TEST_F(PlyTest, FanTriangulatesPolygons) {
  PlyBytes ply = header(5, 2);
  ply.vertex(0, 0, 0).vertex(1, 0, 0).vertex(1, 1, 0).vertex(0, 1, 0).vertex(-1, 0.5f, 0);
  ply.put<std::uint8_t>(4).put(0).put(1).put(2).put(3);        // quad
  ply.put<std::uint8_t>(5).put(0).put(1).put(2).put(3).put(4);  // pentagon
  const Mesh mesh = load_ply(write(ply.bytes));
  const std::vector<gpu::Triangle> expected = {
      {0, 0, 0, 1, 0, 0, 1, 1, 0}, {0, 0, 0, 1, 1, 0, 0, 1, 0},                               // quad
      {0, 0, 0, 1, 0, 0, 1, 1, 0}, {0, 0, 0, 1, 1, 0, 0, 1, 0}, {0, 0, 0, 0, 1, 0, -1, 0.5f, 0},  // pentagon
  };
  EXPECT_TRUE(same_triangles(mesh.triangles, expected));
  EXPECT_EQ(mesh.degenerate, 0u);
}

TEST_F(PlyTest, SkipsOtherPropertiesAndElements) {
  PlyBytes ply;
  ply.text("ply\r\nformat binary_little_endian 1.0\r\ncomment made by hand\r\nobj_info test\r\n")
      .text("element material 1\r\nproperty double shininess\r\n")
      .text("element vertex 3\r\nproperty uchar red\r\nproperty float x\r\nproperty double weight\r\n")
      .text("property float y\r\nproperty short tag\r\nproperty float nx\r\nproperty float z\r\n")
      .text("property uint8 alpha\r\n")
      .text("element face 1\r\nproperty int flags\r\nproperty list uchar uint vertex_index\r\n")
      .text("property uchar red\r\nelement edge 2\r\nproperty int vertex1\r\nproperty int vertex2\r\n")
      .text("end_header\r\n");
  ply.put(0.5);
  for (int i = 0; i < 3; ++i)
    ply.put<std::uint8_t>(200).put(float(i)).put(-1.0).put(float(i * 2)).put<std::int16_t>(7).put(9.0f)
        .put(float(i * 3)).put<std::uint8_t>(255);
  ply.put<std::int32_t>(-1).put<std::uint8_t>(3).put(0u).put(1u).put(2u).put<std::uint8_t>(17);
  ply.put(0).put(1).put(1).put(2);
  const Mesh mesh = load_ply(write(ply.bytes));
  const std::vector<gpu::Triangle> expected = {{0, 0, 0, 1, 2, 3, 2, 4, 6}};
  EXPECT_TRUE(same_triangles(mesh.triangles, expected));
  EXPECT_EQ(mesh.degenerate, 1u);  // collinear
}

TEST_F(PlyTest, AcceptsEveryIntegerCountType) {
  const std::vector<gpu::Triangle> expected = {{0, 0, 0, 1, 0, 0, 0, 1, 0}, {0, 0, 0, 0, 1, 0, 0, 0, 1}};
  auto with_count = [&]<class Count>(std::string_view count_type) {
    SCOPED_TRACE(std::string(count_type));
    PlyBytes ply = header(4, 2, kXyz, "property list " + std::string(count_type) + " int vertex_indices\n");
    ply.unit_vertices().vertex(0, 0, 1);
    ply.put<Count>(3);
    ply.put(0).put(1).put(2);
    ply.put<Count>(3);
    ply.put(0).put(2).put(3);
    EXPECT_TRUE(same_triangles(load_ply(write(ply.bytes)).triangles, expected));
  };
  with_count.operator()<std::uint8_t>("uint8");
  with_count.operator()<std::uint16_t>("ushort");
  with_count.operator()<std::uint16_t>("uint16");
  with_count.operator()<std::uint32_t>("uint");
  with_count.operator()<std::int32_t>("int32");
  with_count.operator()<std::int8_t>("char");
  with_count.operator()<std::int16_t>("short");
}

TEST_F(PlyTest, CountsDegenerateTriangles) {
  PlyBytes ply = header(4, 4);
  ply.unit_vertices().vertex(2, 0, 0);
  ply.triangle(0, 1, 2);  // proper
  ply.triangle(0, 0, 2);  // repeated vertex
  ply.triangle(0, 1, 3);  // collinear
  ply.triangle(2, 2, 2);  // a point
  const Mesh mesh = load_ply(write(ply.bytes));
  EXPECT_EQ(mesh.triangles.size(), 4u);
  EXPECT_EQ(mesh.degenerate, 3u);
}

TEST_F(PlyTest, BoundsCoverOnlyReferencedVertices) {
  PlyBytes ply = header(4, 1);
  ply.vertex(0, 0, 0).vertex(1, 0, 0).vertex(100, 100, 100).vertex(0, 1, 0).triangle(0, 1, 3);
  const Mesh mesh = load_ply(write(ply.bytes));
  EXPECT_EQ(mesh.bounds.max_x, 1.0f);
  EXPECT_EQ(mesh.bounds.max_y, 1.0f);
  EXPECT_EQ(mesh.bounds.max_z, 0.0f);
}

TEST_F(PlyTest, RejectsOtherFormats) {
  std::string ascii = one_triangle().bytes;
  ascii.replace(ascii.find("binary_little_endian"), 20, "ascii");
  expect_error(ascii, "ASCII PLY is not supported: convert with `python -m harness scenes import FILE`");
  std::string big_endian = one_triangle().bytes;
  big_endian.replace(big_endian.find("binary_little_endian"), 20, "binary_big_endian");
  expect_error(big_endian, "binary big-endian PLY is not supported: convert with");
  expect_error("solid cube\nendsolid\n", "not a PLY file");
  expect_error("ply\nformat binary_little_endian 1.0\nelement vertex 3\n", "no end_header");
}

TEST_F(PlyTest, RejectsSizeMismatches) {
  const std::string valid = one_triangle().bytes;
  expect_error(valid.substr(0, valid.size() - 1), "face 0: truncated");
  expect_error(valid + '\0', "1 trailing bytes");
  expect_error(header(3, 1).vertex(0, 0, 0).vertex(1, 0, 0).bytes, "vertex 2: truncated");
  PlyBytes two_faces_declared = header(3, 2).unit_vertices().triangle(0, 1, 2);
  expect_error(two_faces_declared.bytes, "face 1: truncated");
  expect_error(header(3, 1).unit_vertices().put<std::uint8_t>(3).put(0).bytes,
               "face 0: truncated");
  expect_error(header(3, 0).unit_vertices().bytes, "no faces");
}

TEST_F(PlyTest, RejectsBadIndicesAndCoordinates) {
  PlyBytes base = header(3, 2).unit_vertices().triangle(0, 1, 2);
  expect_error(PlyBytes(base).triangle(0, 3, 1).bytes, "face 1: vertex index 3 out of range (vertex count 3)");
  expect_error(PlyBytes(base).triangle(-1, 0, 1).bytes, "face 1: vertex index -1 out of range");
  expect_error(PlyBytes(base).put<std::uint8_t>(2).put(0).put(1).bytes, "face 1: 2 vertex indices");

  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  // Unreferenced vertices are checked too.
  expect_error(header(4, 1).unit_vertices().vertex(nan, 0, 0).triangle(0, 1, 2).bytes,
               "vertex 3: coordinate is not finite");
  expect_error(header(3, 1).vertex(0, 0, 0).vertex(1, -inf, 0).vertex(0, 1, 0).triangle(0, 1, 2).bytes,
               "vertex 1: coordinate is not finite");
}

TEST_F(PlyTest, RejectsUnsupportedLayouts) {
  auto triangle_with = [](std::string_view vertex_properties, std::string_view face_properties) {
    return header(3, 1, vertex_properties, face_properties).unit_vertices().triangle(0, 1, 2).bytes;
  };
  expect_error(triangle_with("property float x\nproperty float z\nproperty float w\n", kIndexList),
               "no property 'y'");
  expect_error(triangle_with("property double x\nproperty float y\n", kIndexList), "'x' must be float");
  expect_error(triangle_with(kXyz, "property list uchar int corners\n"), "no list property 'vertex_indices'");
  expect_error(triangle_with(kXyz, "property list uchar float vertex_indices\n"),
               "must have int or uint indices");
  expect_error(triangle_with(kXyz, "property list float int vertex_indices\n"), "floating-point count type");
  expect_error(triangle_with(kXyz, "property list uchar int vertex_indices\nproperty list uchar float uv\n"),
               "face property 'uv' is a list");

  std::string no_faces_element = one_triangle().bytes;
  no_faces_element.replace(no_faces_element.find("element face"), 12, "element facet");
  expect_error(no_faces_element, "no 'face' element");

  PlyBytes list_edges;
  list_edges.text("ply\nformat binary_little_endian 1.0\nelement vertex 3\n").text(kXyz);
  list_edges.text("element face 1\n").text(kIndexList);
  list_edges.text("element edge 1\nproperty list uchar int vertices\nend_header\n");
  list_edges.unit_vertices().triangle(0, 1, 2).put<std::uint8_t>(2).put(0).put(1);
  expect_error(list_edges.bytes, "edge property 'vertices' is a list");
}

TEST_F(PlyTest, MissingFileIsAnError) {
  const auto path = dir_ / "absent.ply";
  try {
    load_ply(path);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), path.string() + ": cannot open: No such file or directory");
  }
}

TEST_F(PlyTest, DirectoryAndFifoAreErrors) {
  const auto fifo = dir_ / "scene.fifo";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  for (const auto& path : {dir_, fifo}) {
    try {
      load_ply(path);  // returns at once: no waiting for a writer to the FIFO
      ADD_FAILURE() << "no error for " << path;
    } catch (const Error& e) {
      EXPECT_EQ(std::string(e.what()), path.string() + ": not a regular file");
    }
  }
}

TEST_F(PlyTest, CommentsMayStandAnywhereInTheHeader) {
  PlyBytes ply;
  ply.text("ply\ncomment first\nformat binary_little_endian 1.0\nobj_info between\nelement vertex 3\n")
      .text("comment inside an element\n")
      .text(kXyz)
      .text("obj_info\nelement face 1\ncomment\n")
      .text(kIndexList)
      .text("comment last\nend_header\n")
      .unit_vertices()
      .triangle(0, 1, 2);
  EXPECT_EQ(load_ply(write(ply.bytes)).triangles.size(), 1u);
}

TEST_F(PlyTest, LoadsHalfAMillionTrianglesQuickly) {
  std::mt19937 random(42);
  std::uniform_real_distribution<float> coordinate(-100, 100);
  std::vector<gpu::Triangle> triangles(500'000);
  for (auto& t : triangles)
    t = {coordinate(random), coordinate(random), coordinate(random), coordinate(random), coordinate(random),
         coordinate(random), coordinate(random), coordinate(random), coordinate(random)};
  const auto path = dir_ / "large.ply";
  write_ply(path, triangles);

  const auto start = std::chrono::steady_clock::now();
  const Mesh mesh = load_ply(path);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_TRUE(same_triangles(mesh.triangles, triangles));
  // ~25 MB: far below a second even on a loaded machine (1 GB must take a few seconds).
  EXPECT_LT(seconds, 1.0);
}

}  // namespace
}  // namespace wbvh
