// Shared plumbing for facerig commands: exit codes, the one-line error format of
// docs/pipeline.md, --quiet/--verbose.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <string>

#include "core/mesh_io.h"

namespace facerig {

struct Mesh;

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;  // bad input or failure
constexpr int kExitUsage = 2;    // bad usage

/// Parses argv with `app` (whose options were added by the caller), checks the output paths
/// (CheckOutputPath on --out, --report, --preview, --heatmap), then calls `run`.
/// Maps CLI11 errors to exit 2, facerig/std exceptions to exit 1 with the line
/// "facerig <command>: error: <message>" on stderr.
int RunCommand(const std::string& command, CLI::App& app, int argc, char** argv,
               const std::function<void()>& run);

/// Adds --quiet and --verbose to `app`; they take effect when RunCommand parses.
void AddVerbosityFlags(CLI::App& app);

/// Before any work: an output file (a path with an extension) needs an existing, writable
/// folder and must not be a folder itself; an output folder (no extension, or a trailing
/// '/') may be created, so its nearest existing ancestor must be a writable folder.
/// Throws IoError naming `option` and the path.
void CheckOutputPath(const std::string& path, const std::string& option);

/// Refuses a mesh whose size (largest bounding-box side, in mm after `mm_per_unit`) is not
/// a face's or a scanned body's: under 10 mm or over 5 m is almost always a wrong --units.
/// `mm_per_unit` 0 (auto) skips the check. Throws InvalidInput naming `path`.
void CheckFaceSize(const Mesh& mesh, double mm_per_unit, const std::string& path);

/// Parses --units (mm|cm|m|dm) to the factor that converts to millimetres.
double UnitsToMillimetres(const std::string& units);

/// Adds --mesh NAME to `app`: which node or mesh of a glTF input is the face.
void AddGltfMeshOption(CLI::App& app, std::string& name);

/// Read options for a mesh named on the command line: a glTF file's `gltf_mesh`, and its metres
/// read as millimetres unless the command's --units was given (then the file's numbers are
/// read as they are, for --units to scale like any other format's).
/// A glTF file without --mesh reads the mesh that holds the detected face
/// (landmarks/gltf_face.h), as FaceReadOptions.
ReadMeshOptions CliReadOptions(const std::string& gltf_mesh, const CLI::App& app);

/// Default read options of the commands: a glTF's face mesh is the one that holds the
/// detected face (PickGltfFaceNode), not merely the largest.
ReadMeshOptions FaceReadOptions();

}  // namespace facerig
