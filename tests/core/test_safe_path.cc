// Names read from files never choose where facerig writes or reads (core/safe_path.h).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "core/errors.h"
#include "core/mesh_io.h"
#include "core/safe_path.h"

namespace facerig {
namespace {

namespace fs = std::filesystem;

TEST(SafePath, FileStemsAreRefusedWithTheReason) {
  EXPECT_EQ(FileStemProblem("smile_l"), "");
  EXPECT_EQ(FileStemProblem("take01.frame-0003"), "");
  EXPECT_EQ(FileStemProblem("..x"), "");  // a name, not the parent folder
  EXPECT_EQ(FileStemProblem(""), "is empty");
  EXPECT_EQ(FileStemProblem("."), "is '.'");
  EXPECT_EQ(FileStemProblem(".."), "is '..'");
  EXPECT_EQ(FileStemProblem("/tmp/abs_escape"), "holds a path separator");
  EXPECT_EQ(FileStemProblem("../../escape"), "holds a path separator");
  EXPECT_EQ(FileStemProblem("a\\b"), "holds a path separator");
  EXPECT_EQ(FileStemProblem(std::string("a\0b", 3)), "holds control character 0x00");
  EXPECT_EQ(FileStemProblem("a\nb"), "holds control character 0x0a");
  EXPECT_EQ(FileStemProblem("a\x7f"), "holds control character 0x7f");
  EXPECT_EQ(FileStemProblem(std::string(200, 'a')), "");
  EXPECT_EQ(FileStemProblem(std::string(201, 'a')), "is over 200 bytes");
  FileStemOptions small;
  small.max_bytes = 4;
  EXPECT_EQ(FileStemProblem("abcde", small), "is over 4 bytes");
  small.max_bytes = 0;
  EXPECT_THROW(small.Check(), InvalidInput);
}

TEST(SafePath, CheckNamesTheFrameAndTheFile) {
  try {
    CheckFileStem(std::string("../x\0y", 6), "motion frame name", "m.json");
    FAIL() << "no error";
  } catch (const InvalidInput& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("motion frame name \"../x\\x00y\""), std::string::npos) << what;
    EXPECT_NE(what.find("m.json"), std::string::npos) << what;
    EXPECT_EQ(what.find('\0'), std::string::npos);
    EXPECT_EQ(what.find('\n'), std::string::npos);
  }
  EXPECT_THROW(CheckFileStems({"a", "b", "a"}, "frame name", "m.json"), InvalidInput);
  EXPECT_NO_THROW(CheckFileStems({"a", "b"}, "frame name", "m.json"));
  EXPECT_EQ(PathInFolder("out", "mix07", ".ply", "frame", "m.json"),
            (fs::path("out") / "mix07.ply").string());
  EXPECT_THROW(PathInFolder("out", "/tmp/x", ".ply", "frame", "m.json"), InvalidInput);
  EXPECT_EQ(PrintableName(std::string(100, 'n')).size(), 64u + 3u);
}

TEST(SafePath, RelativePathsStayInsideTheirFolder) {
  EXPECT_EQ(PathInside("/data/cap/images", "cam0/000.png"), "/data/cap/images/cam0/000.png");
  EXPECT_EQ(PathInside("/data/cap/images", "cam0\\000.png"), "/data/cap/images/cam0/000.png");
  EXPECT_EQ(PathInside("/data/cap/images", "a/../b.png"), "/data/cap/images/b.png");
  EXPECT_EQ(PathInside("/data/cap/images", "../secret.png"), "");
  EXPECT_EQ(PathInside("/data/cap/images", "a/../../secret.png"), "");
  EXPECT_EQ(PathInside("/data/cap/images", "/etc/passwd"), "");
  EXPECT_EQ(PathInside("/data/cap/images", ".."), "");
  EXPECT_EQ(PathInside("/data/cap/images", "."), "");
  EXPECT_EQ(PathInside("/data/cap/images", ""), "");
  EXPECT_EQ(PathInside("/data/cap/images", std::string("a\0b", 3)), "");
  // A texture named by the machine that wrote the file is looked for beside the mesh.
  EXPECT_EQ(FileNamedIn("/data/scan", "C:\\Users\\me\\skin.png"), "/data/scan/skin.png");
  EXPECT_EQ(FileNamedIn("/data/scan", "/home/other/skin.png"), "/data/scan/skin.png");
  EXPECT_EQ(FileNamedIn("/data/scan", "../../etc/skin.png"), "/data/scan/skin.png");
  EXPECT_EQ(FileNamedIn("/data/scan", "tex/skin.png"), "/data/scan/tex/skin.png");
  EXPECT_EQ(FileNamedIn("/data/scan", ".."), "");
}

// An OBJ whose MTL and texture names point outside its folder reads neither from there.
TEST(SafePath, MeshReadersReadTexturesOnlyBesideTheMesh) {
  const fs::path root = fs::path(FACERIG_TEST_TMP) / "safe_path";
  fs::remove_all(root);
  fs::create_directories(root / "scan");
  const cv::Mat red(4, 4, CV_8UC3, cv::Scalar(0, 0, 255)),
      blue(4, 4, CV_8UC3, cv::Scalar(255, 0, 0));
  cv::imwrite((root / "outside.png").string(), red);
  std::ofstream(root / "outside.mtl") << "newmtl m\nmap_Kd outside.png\n";
  const std::string obj = "v 0 0 0\nv 10 0 0\nv 0 10 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n";
  std::ofstream(root / "scan" / "escape.obj") << "mtllib ../outside.mtl\nusemtl m\n" << obj;
  EXPECT_FALSE(ReadMesh((root / "scan" / "escape.obj").string()).has_texture());
  // The same names inside the folder are read.
  cv::imwrite((root / "scan" / "skin.png").string(), blue);
  std::ofstream(root / "scan" / "inside.mtl")
      << "newmtl m\nmap_Kd " << (root / "outside.png").string() << "\n";
  std::ofstream(root / "scan" / "inside.obj") << "mtllib inside.mtl\nusemtl m\n" << obj;
  EXPECT_FALSE(ReadMesh((root / "scan" / "inside.obj").string()).has_texture())
      << "an absolute texture outside the folder was read";
  std::ofstream(root / "scan" / "inside.mtl") << "newmtl m\nmap_Kd /elsewhere/skin.png\n";
  const Mesh m = ReadMesh((root / "scan" / "inside.obj").string());
  ASSERT_TRUE(m.has_texture());
  EXPECT_EQ(m.texture.at<cv::Vec3b>(0, 0), cv::Vec3b(255, 0, 0));
  EXPECT_EQ(fs::path(m.texture_path).filename(), "skin.png");
}

}  // namespace
}  // namespace facerig
