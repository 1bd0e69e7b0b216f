// The image cue: dlib's HOG face detector and 68-point shape predictor (iBUG / Multi-PIE
// markup) run on renders of the mesh, back-projected onto the surface through the renderer's
// triangle-id buffer, with a robust consensus over views.
//
// Renders (core/render.h): perspective, `image_size` px square, the face filling ~60% of the
// frame, Lambert shading with 0.35 ambient and a light from the camera side (flat shading
// finds no face on grey meshes); texture or vertex colour where present, else grey. Where the
// mouth is open the renderer shows the background through it, which fools the predictor, so
// the background is dark red (the mouth interior). Back-projection accepts only front-facing
// surface pixels (normal toward the camera) and otherwise snaps to the nearest such pixel
// within `max_snap_px` (inner-lip points otherwise fall through the mouth gap).
// Consensus: per point, the geometric median of the views' 3D points; views further than
// 3x the median spread (and > 4 mm) from it are dropped and the mean of the rest is taken.
//
// The shape predictor (~95 MB) is loaded once per process and shared (thread-safe).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/mesh.h"
#include "landmarks/face_frame.h"

namespace facerig {

struct DlibLandmarksOptions {
  std::string model_path = "/usr/share/dlib/shape_predictor_68_face_landmarks.dat";
  /// Render size (pixels, square), 200..4000.
  int image_size = 800;
  /// Views: yaw angles (degrees) about the face's up axis, each rendered frontal in pitch.
  std::vector<double> yaw_deg = {0.0, -15.0, 15.0};
  /// Pitch angles (degrees, + looks from above) added as extra views.
  std::vector<double> pitch_deg = {};
  /// Lambert ambient term (0..1).
  double ambient = 0.35;
  /// Back-projection snap radius (pixels) to the nearest front-facing surface pixel.
  double max_snap_px = 15.0;
  /// Also try the face upside down when no face is found upright (costs one more render).
  bool try_flipped = false;
  bool Check() const;
};

struct Dlib68Result {
  /// Views rendered and views in which a face was found.
  int views = 0;
  int views_with_face = 0;
  /// 68 points in mesh coordinates (mesh units); valid where vertex[i] >= 0.
  std::vector<Eigen::Vector3d> points;
  /// 68 nearest mesh vertices (-1 = not found).
  std::vector<int> vertex;
  /// 68 spreads (mm): median distance of the views' back-projections from the consensus.
  std::vector<double> spread_mm;
  /// Per view: the 2D points (68, pixels) and the detector box, for previews and tests.
  std::vector<std::vector<Eigen::Vector2d>> view_points;
  bool found() const { return views_with_face > 0; }
};

/// Runs the image cue. Throws IoError if the model file cannot be read, InvalidInput on bad
/// options or mesh. A face that is not found gives views_with_face == 0 (not an error).
Dlib68Result DetectDlib68(const Mesh& mesh, const FaceFrame& frame,
                          const DlibLandmarksOptions& options = {});

/// Loads (once) the shape predictor; later calls return immediately. Throws IoError.
void PreloadDlibModel(const std::string& model_path);

}  // namespace facerig
