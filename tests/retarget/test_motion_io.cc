#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/errors.h"
#include "retarget/transfer_motion.h"
#include "retarget_test_util.h"

namespace facerig {
namespace {

FeatureMotion SmallMotion() {
  FeatureMotion m;
  m.ids = {4, 7, 9};
  for (int f = 0; f < 3; ++f) {
    RowMatrixX3d P(3, 3);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) P(r, c) = 0.125 * (f + 1) * (r + 2 * c) - 3.0 / (r + 1);
    m.frames.push_back(P);
    m.frame_names.push_back("frame_" + std::to_string(f));
  }
  return m;
}

TEST(MotionIo, RoundTripsExactly) {
  std::filesystem::create_directories(FACERIG_TEST_TMP);
  const std::string path = std::string(FACERIG_TEST_TMP) + "/motion_roundtrip.json";
  const FeatureMotion m = SmallMotion();
  WriteMotion(path, m);
  const FeatureMotion r = ReadMotion(path);
  ASSERT_EQ(r.num_frames(), 3);
  EXPECT_EQ(r.ids, m.ids);
  EXPECT_EQ(r.frame_names, m.frame_names);
  for (int f = 0; f < 3; ++f) EXPECT_EQ((r.frames[f] - m.frames[f]).cwiseAbs().maxCoeff(), 0.0);
  const auto j = nlohmann::json::parse(ReadFileToString(path));
  EXPECT_EQ(j["format"], "facerig.motion");
  EXPECT_EQ(j["version"], 1);
  EXPECT_EQ(j["units"], "mm");
  EXPECT_EQ(j["features"], 3);
}

TEST(MotionIo, RejectsBadInput) {
  const auto good = nlohmann::json::parse(MotionToJsonText(SmallMotion()));
  auto with = [&](const std::function<void(nlohmann::json&)>& edit) {
    nlohmann::json j = good;
    edit(j);
    return j.dump();
  };
  EXPECT_NO_THROW(MotionFromJsonText(good.dump(), "good"));
  EXPECT_THROW(MotionFromJsonText("{not json", "x"), InvalidInput);
  EXPECT_THROW(MotionFromJsonText(with([](auto& j) { j["format"] = "facerig.rig"; }), "x"),
               InvalidInput);
  EXPECT_THROW(MotionFromJsonText(with([](auto& j) { j["version"] = 2; }), "x"), InvalidInput);
  EXPECT_THROW(MotionFromJsonText(with([](auto& j) { j["units"] = "m"; }), "x"), InvalidInput);
  EXPECT_THROW(MotionFromJsonText(with([](auto& j) { j["features"] = 4; }), "x"), InvalidInput);
  EXPECT_THROW(
      MotionFromJsonText(with([](auto& j) { j["frames"] = nlohmann::json::array(); }), "x"),
      InvalidInput);
  EXPECT_THROW(MotionFromJsonText(with([](auto& j) {
                                    j["frames"][1]["positions"][0] = {1, 2};
                                  }),
                                  "x"),
               InvalidInput);
  EXPECT_THROW(
      MotionFromJsonText(with([](auto& j) { j["frames"][1]["positions"][0][0] = "a"; }), "x"),
      InvalidInput);
  EXPECT_THROW(MotionFromJsonText(with([](auto& j) { j["ids"] = {1, 2}; }), "x"), InvalidInput);
  EXPECT_THROW(MotionFromJsonText(with([](auto& j) { j["frames"][0].erase("name"); }), "x"),
               InvalidInput);
  EXPECT_THROW(ReadMotion(std::string(FACERIG_TEST_TMP) + "/no_such_motion.json"), IoError);
}

TEST(MotionIo, FromMeshesChecksVertexCountAndReadsFeatureVertices) {
  const SynthFace a = GenerateSynthFace(BuiltinIdentity(0), {}, testing::SynthOptions(2500));
  const Features f = testing::SynthFeatures(a, 40);
  const Mesh smile = MakeFace(BuiltinIdentity(0), {{"smile_l", 1.0}}, testing::SynthOptions(2500));
  const FeatureMotion m = MotionFromMeshes(f, {a.mesh, smile}, {"neutral", "smile"});
  ASSERT_EQ(m.num_frames(), 2);
  ASSERT_EQ(m.num_features(), 40);
  const auto d = ActorDisplacements(m, f);
  EXPECT_EQ(d[0].cwiseAbs().maxCoeff(), 0.0);
  EXPECT_GT(d[1].rowwise().norm().maxCoeff(), 1.0);  // a smile moves the mouth corner by mm
  for (int k = 0; k < 40; ++k)
    EXPECT_EQ((m.frames[1].row(k) - smile.V.row(f.items[k].vertex)).norm(), 0.0);
  const Mesh other = MakeFace(BuiltinIdentity(0), {}, testing::SynthOptions(4000));
  EXPECT_THROW(MotionFromMeshes(f, {a.mesh, other}, {"a", "b"}), InvalidInput);
  EXPECT_THROW(MotionFromMeshes(f, {a.mesh}, {"a", "b"}), InvalidInput);
  // Ids that the actor lacks.
  FeatureMotion bad = m;
  bad.ids[0] = 100000;
  EXPECT_THROW(ActorDisplacements(bad, f), InvalidInput);
  EXPECT_THROW(ParseTransferMode("sideways"), InvalidInput);
  EXPECT_EQ(ParseTransferMode("local"), TransferMode::kLocal);
}

}  // namespace
}  // namespace facerig
