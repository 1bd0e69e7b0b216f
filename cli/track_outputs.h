// What `facerig track` and the pipeline's track stage write from a tracked take: the motion,
// the report, the preview, and the frame loader both use (cli/cmd_track.cc, cli/pipeline.cc).
#pragma once

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "retarget/export_gltf.h"
#include "retarget/motion_io.h"
#include "rig/rig.h"
#include "track/take_frames.h"
#include "track/track_take.h"

namespace facerig {

/// Frame `frame` of a take in mm, checked to be a face of plausible size; a reader's or a
/// capture's error becomes one InvalidInput naming the frame.
Mesh LoadCheckedTakeFrame(const TakeFrame& frame, double mm_per_unit);

/// The tracked take as facerig.motion: positions, head poses and fits per frame.
FeatureMotion TrackedMotion(const Rig& rig, const TrackResult& result);

/// The rig's rest mesh with vertices `V` (rig frame), moved into the take by `pose` when given.
Mesh PosedRigMesh(const Rig& rig, const RowMatrixX3d& V, const HeadPose* pose);

/// Scan and tracked surface (residual to the scan as a heatmap, 0-2 mm) of the first, middle
/// and last frames, each seen as the head faces.
cv::Mat TrackPreview(const Rig& rig, const std::vector<TakeFrame>& frames, double mm_per_unit,
                     const TrackResult& result);

/// The take's scans for the viewer (take.glb, ExportFrameMeshesGltf): each reduced by vertex
/// clustering on a grid of `cell_mm` (capture/cluster_vertices.h), then moved by the inverse of
/// `first_pose` (frame 0's tracked head pose), so that frame 0 lies on the rig's rest and the
/// scans move as actor.glb's root does (TransferHeadMotion about frame 0). Atomic.
GltfExportStats ExportTakeScans(const std::string& path, std::vector<Mesh> scans,
                                const std::vector<std::string>& names, const HeadPose& first_pose,
                                double fps, double cell_mm);

/// facerig.track_report: per-frame residuals, coverage, start and flags; seconds per part.
nlohmann::json TrackReport(const TrackResult& result, const std::string& take,
                           const std::string& kind);

}  // namespace facerig
