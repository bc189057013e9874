#include "scene/views.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "common/error.h"

namespace wbvh {
namespace {

std::filesystem::path write_text(const std::string& name, const std::string& text) {
  const auto path = std::filesystem::path(::testing::TempDir()) / name;
  std::ofstream(path) << text;
  return path;
}

// The message of the error load_views throws for `text`.
std::string load_error(const std::string& text) {
  const auto path = write_text("bad_views.json", text);
  try {
    load_views(path);
  } catch (const Error& e) {
    const std::string message = e.what();
    EXPECT_EQ(message.rfind(path.string(), 0), 0u) << message;  // names the file first
    return message;
  }
  ADD_FAILURE() << "no error for " << text;
  return "";
}

TEST(Views, RoundTrip) {
  const std::vector<View> views{{"front", {0, 1, 5}, {0, 1, 0}, {0, 1, 0}, 45.0f},
                                {"top-2", {0.5f, 9, 0}, {0, 0, 0}, {0, 0, -1}, 70.0f}};
  const auto path = std::filesystem::path(::testing::TempDir()) / "views.json";
  write_views(path, views);
  const auto loaded = load_views(path);
  ASSERT_EQ(loaded.size(), 2u);
  EXPECT_EQ(loaded[1].name, "top-2");
  EXPECT_EQ(loaded[1].position, views[1].position);
  EXPECT_EQ(loaded[1].up, views[1].up);
  EXPECT_EQ(loaded[0].fov_y_deg, 45.0f);
}

TEST(Views, ErrorsNameTheField) {
  const std::string ok = R"("position": [0, 0, 1], "look_at": [0, 0, 0], "up": [0, 1, 0], "fov_y_deg": 40)";
  EXPECT_NE(load_error("{").find("not valid JSON"), std::string::npos);
  EXPECT_NE(load_error(R"({"views": []})").find("views: expected a non-empty array"), std::string::npos);
  EXPECT_NE(load_error(R"({"views": [{"name": "a"}]})").find("views[0].position: missing"), std::string::npos);
  EXPECT_NE(load_error(R"({"views": [{"name": "a", )" + ok + R"(, "zoom": 2}]})").find("views[0].zoom: unknown"),
            std::string::npos);
  EXPECT_NE(load_error(R"({"views": [{"name": "a", )" + ok + R"(}, {"name": "a", )" + ok + "}]}")
                .find("views[1].name"),
            std::string::npos);
  EXPECT_NE(load_error(R"({"views": [{"name": "a", "position": [0, 0, "1"], "look_at": [0, 0, 0], "up": [0, 1, 0],
                        "fov_y_deg": 40}]})")
                .find("views[0].position[2]"),
            std::string::npos);
  EXPECT_NE(load_error(R"({"views": [{"name": "a", "position": [0, 0, 1], "look_at": [0, 0, 0], "up": [0, 0, 3],
                        "fov_y_deg": 40}]})")
                .find("views[0].up: is parallel"),
            std::string::npos);
  EXPECT_NE(load_error(R"({"views": [{"name": "a", "position": [0, 0, 1], "look_at": [0, 0, 0], "up": [0, 1, 0],
                        "fov_y_deg": 180}]})")
                .find("views[0].fov_y_deg"),
            std::string::npos);
  EXPECT_NE(load_error(R"({"views": [{"name": "a/b", )" + ok + "}]}").find("views[0].name"), std::string::npos);
}

TEST(Views, RefusesDuplicateKeysNamingThem) {
  const std::string view = R"({"name": "a", "position": [0, 0, 1], "look_at": [0, 0, 0], "up": [0, 1, 0],
                               "fov_y_deg": 40})";
  EXPECT_NE(load_error(R"({"views": [)" + view + R"(], "views": [)" + view + "]}").find("\"views\": duplicate key"),
            std::string::npos);
  const std::string twice_up = R"({"views": [{"name": "a", "position": [0, 0, 1], "look_at": [0, 0, 0],
                                   "up": [0, 1, 0], "up": [1, 0, 0], "fov_y_deg": 40}]})";
  EXPECT_NE(load_error(twice_up).find("\"up\": duplicate key"), std::string::npos);
  // The same key in two different objects is no duplicate.
  const auto path = write_text("two_views.json", R"({"views": [)" + view + ", " +
                                                     std::string(view).replace(view.find("\"a\""), 3, "\"b\"") + "]}");
  EXPECT_EQ(load_views(path).size(), 2u);
}

TEST(Views, DirectoryIsAnErrorNamingIt) {
  const auto folder = std::filesystem::path(::testing::TempDir()) / "views_folder.json";
  std::filesystem::create_directories(folder);
  try {
    load_views(folder);
    ADD_FAILURE() << "no error for a directory";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), folder.string() + ": not a regular file");
  }
}

// Inputs the fuzzer (vulkan_core/fuzz) once crashed the reader with.
TEST(Views, FuzzFindingsAreErrorsNamingTheFile) {
  const auto path = std::filesystem::path(WBVH_TEST_DATA) / "fuzz/views_number_overflow.json";
  try {
    load_views(path);
    ADD_FAILURE() << "no error for " << path;
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()).rfind(path.string() + ": not valid JSON: ", 0), 0u) << e.what();
  }
}

}  // namespace
}  // namespace wbvh
