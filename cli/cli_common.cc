#include "cli/cli_common.h"

#include <fcntl.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <new>

#include "core/errors.h"
#include "core/mesh.h"
#include "core/progress.h"
#include "landmarks/gltf_face.h"

namespace facerig {
namespace {
bool g_quiet = false;
bool g_verbose = false;
}  // namespace

void AddVerbosityFlags(CLI::App& app) {
  app.add_flag("-q,--quiet", g_quiet, "Print nothing but errors");
  app.add_flag("-v,--verbose", g_verbose, "Print more detail");
}

namespace {

// A mesh written to DIR/STEM.ply or .obj brings its texture DIR/STEM.png (and DIR/STEM.mtl):
// no other output of the same command may be one of those files.
void CheckMeshCompanions(const CLI::App& app) {
  namespace fs = std::filesystem;
  const CLI::Option* out = app.get_option_no_throw("--out");
  if (!out || out->count() == 0) return;
  const fs::path mesh(out->as<std::string>());
  const std::string ext = mesh.extension().string();
  if (ext != ".ply" && ext != ".obj") return;
  for (const char* companion : {".png", ".mtl"}) {
    const fs::path taken = fs::path(mesh).replace_extension(companion).lexically_normal();
    for (const char* name : {"--report", "--preview", "--heatmap"}) {
      const CLI::Option* opt = app.get_option_no_throw(name);
      if (!opt || opt->count() == 0) continue;
      if (fs::path(opt->as<std::string>()).lexically_normal() == taken)
        throw InvalidInput(std::string(name) + " " + opt->as<std::string>() +
                           " is where the mesh's texture goes (--out " + mesh.string() +
                           " writes " + taken.string() + " beside it); give it another name");
    }
  }
}

}  // namespace

int RunCommand(const std::string& command, CLI::App& app, int argc, char** argv,
               const std::function<void()>& run) {
  g_quiet = g_verbose = false;
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "facerig %s: error: %s; see 'facerig %s --help'\n", command.c_str(),
                 e.what(), command.c_str());
    return kExitUsage;
  }
  SetVerbosity(g_quiet ? Verbosity::kQuiet : g_verbose ? Verbosity::kVerbose : Verbosity::kNormal);
  try {
    for (const char* name : {"--out", "--report", "--preview", "--heatmap"}) {
      const CLI::Option* opt = app.get_option_no_throw(name);
      if (opt && opt->count() > 0) CheckOutputPath(opt->as<std::string>(), name);
    }
    CheckMeshCompanions(app);
    run();
  } catch (const Error& e) {
    std::fprintf(stderr, "facerig %s: error: %s\n", command.c_str(), e.what());
    return kExitFailure;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "facerig %s: error: out of memory; try a smaller input\n",
                 command.c_str());
    return kExitFailure;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "facerig %s: error: %s\n", command.c_str(), e.what());
    return kExitFailure;
  }
  return kExitOk;
}

void CheckOutputPath(const std::string& path, const std::string& option) {
  namespace fs = std::filesystem;
  if (path.empty()) return;
  const fs::path p(path);
  const bool folder = path.back() == '/' || !p.has_extension();
  std::error_code ec;
  if (!folder && fs::is_directory(p, ec)) {
    throw IoError("output " + path + " is a folder, " + option + "; name a file");
  }
  fs::path dir = p.parent_path();
  if (folder) {
    dir = p;
    while (!dir.empty() && !fs::exists(dir, ec)) dir = dir.parent_path();
  }
  if (dir.empty()) dir = ".";
  if (!fs::exists(dir, ec)) {
    throw IoError("output folder " + dir.string() + " does not exist, " + option + " " + path +
                  "; create it first or choose another output folder");
  }
  if (!fs::is_directory(dir, ec)) {
    throw IoError(dir.string() + " is not a folder, " + option + " " + path +
                  "; choose another output path");
  }
  // Try it (access() says yes to root even where the file system refuses, e.g. /proc).
  const fs::path probe = dir / (".facerig-write-test-" + std::to_string(::getpid()));
  const int fd = ::open(probe.c_str(), O_CREAT | O_EXCL | O_WRONLY, 0600);
  if (fd >= 0) {
    ::close(fd);
    ::unlink(probe.c_str());
  } else {
    throw IoError("output folder " + dir.string() + " is not writable, " + option + " " + path +
                  "; choose another output folder");
  }
}

void CheckFaceSize(const Mesh& mesh, double mm_per_unit, const std::string& path) {
  if (mm_per_unit <= 0 || mesh.V.rows() == 0) return;
  const double extent =
      (mesh.V.colwise().maxCoeff() - mesh.V.colwise().minCoeff()).maxCoeff() * mm_per_unit;
  if (std::isfinite(extent) && extent >= 10.0 && extent <= 5000.0) return;
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.4g", extent);
  throw InvalidInput("the mesh is " + std::string(buf) + " mm across, " + path +
                     "; a face is about 100-300 mm across: check its units (--units)");
}

double UnitsToMillimetres(const std::string& units) {
  if (units == "mm") return 1.0;
  if (units == "cm") return 10.0;
  if (units == "dm") return 100.0;
  if (units == "m") return 1000.0;
  throw InvalidInput("unknown units '" + units + "', --units; use mm, cm, dm or m");
}

void AddGltfMeshOption(CLI::App& app, std::string& name) {
  app.add_option("--mesh", name,
                 "glTF input: the node or mesh that is the face (default: the mesh that holds "
                 "the detected face)");
}

ReadMeshOptions FaceReadOptions() {
  ReadMeshOptions ro;
  ro.gltf_face_picker = &PickGltfFaceNode;
  return ro;
}

ReadMeshOptions CliReadOptions(const std::string& gltf_mesh, const CLI::App& app) {
  ReadMeshOptions ro = FaceReadOptions();
  ro.gltf_mesh = gltf_mesh;
  const CLI::Option* units = app.get_option_no_throw("--units");
  if (units && units->count() > 0) ro.gltf_mm_per_unit = 1.0;
  return ro;
}

}  // namespace facerig
