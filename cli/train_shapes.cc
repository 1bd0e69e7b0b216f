#include "cli/train_shapes.h"

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "cli/commands.h"
#include "core/errors.h"
#include "core/mesh_io.h"
#include "core/progress.h"

namespace facerig {

namespace {

double BoxDiagonal(const RowMatrixX3d& V) {
  if (V.rows() == 0) return 0.0;
  return (V.colwise().maxCoeff() - V.colwise().minCoeff()).norm();
}

}  // namespace

std::vector<RowMatrixX3d> ReadTrainingShapes(const Rig& rig, const std::string& dir,
                                             const std::string& option,
                                             std::vector<std::string>* names) {
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) {
    throw InvalidInput("training folder " + dir + " does not exist, " + option +
                       "; give the folder of the actor's expression meshes");
  }
  const std::vector<std::string> files = ExpandMeshList({dir});
  if (files.size() < 2) {
    throw InvalidInput("one training mesh in " + dir + ", " + option +
                       "; give at least 2 expressions of the actor");
  }
  const double rest = BoxDiagonal(rig.rest.V);
  std::vector<RowMatrixX3d> shapes;
  names->clear();
  // No progress bar here: a bad shape's error must stay the only line on stderr.
  for (size_t i = 0; i < files.size(); ++i) {
    const Mesh m = ReadMesh(files[i]);
    if (m.num_vertices() != rig.num_vertices()) {
      throw InvalidInput("training mesh has " + std::to_string(m.num_vertices()) +
                         " vertices but the rig's mesh has " + std::to_string(rig.num_vertices()) +
                         ", " + files[i] + "; give meshes in the rig's topology (track --dense " +
                         "writes them)");
    }
    if (!m.V.allFinite()) {
      throw InvalidInput("training mesh has a non-finite coordinate, " + files[i] +
                         "; fix or remove that mesh");
    }
    const double ratio = BoxDiagonal(m.V) / std::max(rest, 1e-300);
    if (!(ratio <= 5.0 && ratio >= 0.2)) {
      char r[32];
      std::snprintf(r, sizeof r, "%.3g", ratio);
      throw InvalidInput("training mesh is " + std::string(r) + "x the size of the rig's mesh, " +
                         files[i] + "; give it in the rig's units (mm) and frame");
    }
    shapes.push_back(m.V);
    names->push_back(FrameName(files[i]));
  }
  return shapes;
}

TrainResult TrainRigOnFolder(const std::string& dir, const std::string& option, Rig* rig) {
  std::vector<std::string> names;
  const std::vector<RowMatrixX3d> shapes = ReadTrainingShapes(*rig, dir, option, &names);
  const TrainResult r = TrainRig(*rig, shapes, names);
  ApplyTraining(r, rig);
  char line[256];
  std::snprintf(line, sizeof line,
                "fit: trained on %d shapes (%zu folds, strength %g): held-out mean %.4f / p95 "
                "%.4f mm (untrained %.4f / %.4f)",
                r.shapes, r.folds.size(), r.strength, r.cv_trained.mean_mm, r.cv_trained.p95_mm,
                r.cv_untrained.mean_mm, r.cv_untrained.p95_mm);
  LogInfo(line);
  return r;
}

}  // namespace facerig
